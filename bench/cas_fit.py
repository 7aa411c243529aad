"""Fit the CAS n_y step response with the paper's first-order lag (T, gain, residual).

    .venv/bin/python bench/cas_fit.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rps_vehicle_emu.config import load_airframe
from rps_vehicle_emu.vehicle.identify import cas_step_fit
from rps_vehicle_emu.vehicle.model import ResolvedUncertainty
from rps_vehicle_emu.vehicle.params import Disturbance, Uncertainty

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    af = load_airframe(ROOT / "configs" / "vehicle.toml")
    case2 = Uncertainty(enabled=True, delta_drag=0.1, delta_lift=-0.1, delta_moment=0.3,
                        d_v_mps2=Disturbance(), d_ny_g=Disturbance())
    rows = []
    for label, unc in [("nominal", ResolvedUncertainty.none()),
                       ("Case II Delta_i (-10 % lift, +10 % drag, +30 % moment)",
                        ResolvedUncertainty.resolve(case2, np.random.default_rng(0)))]:
        for step in (0.5, 2.0):
            f = cas_step_fit(af.params, unc, 246.0, 8000.0, step_g=step)
            rows.append({"vehicle": label, "step_g": step, "T_s": round(f.T_s, 4), "gain": round(f.gain, 4),
                         "rms_residual_pct": round(100 * f.rms_residual_g / step, 2), "t63_s": round(f.t63_s, 3),
                         "overshoot_pct": round(100 * f.overshoot_g / step, 2)})
    for r in rows:
        print(json.dumps(r))


if __name__ == "__main__":
    main()
