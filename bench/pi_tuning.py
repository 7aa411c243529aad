"""The plain PI's gains for each link delay, so the SITL baseline is fair (bench/sitl_flights.py).

    python bench/pi_tuning.py [--json out/pi_gains.json]

The PI (bench/pi_station.py: pitch = trim + gamma_ref + Kp e + Ki integral(e), e from the delayed
GLOBAL_POSITION_INT, 20 Hz) is tuned on a simple model of ArduPlane's GUIDED loop, the one issue 27
found to reproduce the SITL PI within 1-5 %: the pitch attitude follows the command after the
uplink and the vehicle's dead time through a first-order lag, pitch e^(-d s) / (T_theta s + 1)
with d = 0.181 s and T_theta = 0.073 s (the shipped profile's dead time; the lag fitted to the
SITL PI), and the flight path follows the pitch, gamma' = (theta - gamma) / T_gamma, T_gamma =
0.05 s. The PI's trim (pitch - gamma when it engages, out of a banked loiter) is off by
TRIM_ERROR_RAD (0.01 rad, the size SITL shows), so the integral has work to do: the flight is 8 s
of hold from engagement, then the prefiltered 0.08 rad step, 30 s. The gains minimise the worst
IAE of those 38 s over the vehicle dead time x 0.6, 1, 1.4 (a PI tuned on the nominal model alone
rings on SITL), Nelder-Mead from Kp = Ki = 0.3, bounded to [0, 3]. The bound A (tau_up + d) is
printed beside each delay: no station that cannot see the pilot's future command does better.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from rps_gcs.pilot.reference import Prefilter, PrefilterParams

DT_S, RATE_HZ, A_RAD, SPAN_S, HOLD_S = 0.005, 20.0, 0.08, 30.0, 8.0
TRIM_ERROR_RAD = 0.01
DEAD_S, T_THETA_S, T_GAMMA_S = 0.181, 0.073, 0.05
DELAYS_MS = (250, 500, 1000)


def reference(n: int) -> np.ndarray:
    """HOLD_S at 0, then the prefiltered step."""
    pf = Prefilter(PrefilterParams(), DT_S)
    out = np.empty(n)
    for k in range(n):
        out[k] = pf.x_c
        pf.step(A_RAD if k * DT_S >= HOLD_S else 0.0)
    return out


def iae(kp: float, ki: float, one_way_s: float, dead_s: float, ref: np.ndarray) -> float:
    """IAE of the flight on the model (the PI at 20 Hz, the model at DT_S)."""
    n = ref.size
    up, down = round((one_way_s + dead_s) / DT_S), round(one_way_s / DT_S)
    every = round(1.0 / (RATE_HZ * DT_S))
    gamma = np.zeros(n)
    cmd = np.zeros(n)
    theta = g = integ = c = 0.0
    a_th, a_g = 1.0 - math.exp(-DT_S / T_THETA_S), 1.0 - math.exp(-DT_S / T_GAMMA_S)
    for k in range(n):
        if k % every == 0:
            e = ref[k] - (gamma[k - down] if k >= down else 0.0)
            integ += e / RATE_HZ
            c = ref[k] + kp * e + ki * integ
        cmd[k] = c
        theta += ((cmd[k - up] if k >= up else 0.0) + TRIM_ERROR_RAD - theta) * a_th
        g += (theta - g) * a_g
        gamma[k] = g
        if abs(g) > 10.0:
            return 1e3  # diverged
    return float(np.sum(np.abs(gamma - ref)) * DT_S)


def tune(one_way_s: float) -> dict:
    ref = reference(round((HOLD_S + SPAN_S) / DT_S))

    def worst(x):
        kp, ki = x
        if not (0.0 <= kp <= 3.0 and 0.0 <= ki <= 3.0):
            return 1e3
        return max(iae(kp, ki, one_way_s, DEAD_S * s, ref) for s in (0.6, 1.0, 1.4))

    r = minimize(worst, [0.3, 0.3], method="Nelder-Mead", options={"xatol": 0.01, "fatol": 1e-4, "maxiter": 200})
    kp, ki = (float(v) for v in r.x)
    return {"one_way_ms": round(one_way_s * 1000), "kp": round(kp, 3), "ki": round(ki, 3),
            "model_iae_rad_s": round(iae(kp, ki, one_way_s, DEAD_S, ref), 4),
            "model_iae_at_0.3_0.3_rad_s": round(iae(0.3, 0.3, one_way_s, DEAD_S, ref), 4),
            "bound_rad_s": round(A_RAD * (one_way_s + DEAD_S), 4)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the gains here")
    a = ap.parse_args(argv)
    rows = [tune(ms / 1000.0) for ms in DELAYS_MS]
    print("| one way [ms] | Kp | Ki | model IAE, 38 s [rad·s] | the same at Kp = Ki = 0.3 | A (τ_up + d) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['one_way_ms']} | {r['kp']} | {r['ki']} | {r['model_iae_rad_s']} | "
              f"{r['model_iae_at_0.3_0.3_rad_s']} | {r['bound_rad_s']} |")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
