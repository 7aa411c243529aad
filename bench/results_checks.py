"""The measurements behind the corrections in docs/results.md (issue 14), one section each.

    .venv/bin/python bench/results_checks.py [--skip-margins] > out/results_checks.md

Every number docs/results.md quotes in "Corrections" comes from this script (≈ 4 min on 2 cores;
the lockstep margins at 60 s are most of it).
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from rps_gcs.control.linear_margin import delay_margin_s
from rps_gcs.control.lqr import Lqr, LqrParams
from rps_gcs.constants import G_MPS2
from rps_gcs.prediction.linear_model import LinearModel
from rps_sim.config import load_sim_config
from rps_sim.lockstep import run
from rps_sim.margin import delay_margin
from rps_sim.metrics import compute

ROOT = Path(__file__).resolve().parents[1]
STIFF = ["controller.lqr.q_theta=600", "controller.lqr.q_integral=80"]
FIG4 = ["controller.lqr.q_theta=6000", "controller.lqr.q_integral=800"]
LQR_NONE = ["controller.kind=lqr", "predictor.kind=none"]


def metrics(job):
    case, sets = job
    return compute(run(load_sim_config(ROOT / "configs" / f"{case}.toml", list(sets))))


def margin(job):
    sets, = job
    return delay_margin(str(ROOT / "configs" / "case2.toml"), list(sets), max_s=2.0, step_s=0.1, tol_s=0.01,
                        criterion="settled")


def delays(total_s: float) -> list[str]:
    return [f"link.uplink_delay_s={total_s / 2}", f"link.downlink_delay_s={total_s / 2}"]


def lqr_linear_margins() -> list[str]:
    out = []
    for label, p in (("LQR (q_θ=60, q_i=8)", LqrParams()),
                     ("stiff LQR (600, 80)", LqrParams(q_theta=600, q_integral=80)),
                     ("Fig. 4 LQR (6000, 800)", LqrParams(q_theta=6000, q_integral=800))):
        model = LinearModel.paper(246.0, 0.28)
        lqr = Lqr(p, model)
        A, B = model.A, model.B
        Aa = np.array([[A[0, 0], A[0, 1], 0.0], [A[1, 0], A[1, 1], 0.0], [1.0, 0.0, 0.0]])
        Ba = np.array([B[0], B[1], 0.0])
        out.append(f"| {label} | K = {np.round(lqr.K, 3).tolist()} | {delay_margin_s(Aa, Ba, lqr.K):.2f} |")
    return out


def lambda_prediction(case: str, sets: list[str], T_s: float) -> tuple[float, float]:
    """lambda_hat(end) from the run, and from dλ̂/dt = γ (T - λ̂) c² Ξ² / (η/ε + k_s) integrated
    along the run's own Ξ (the boundary-layer quasi-steady s = (λ̂ - T) c Ξ / (η/ε + k_s))."""
    r = run(load_sim_config(ROOT / "configs" / f"{case}.toml", sets))
    p = r.config.file.controller.spasm
    gain = p.eta / p.epsilon + p.k_s
    xi = -(G_MPS2 / r.config.file.predictor.V_mps) * r.array("n_y_pred_g") + r.array("theta_c_dot_radps")
    lam, dt = p.lambda_initial, 1.0 / r.config.file.station.control_rate_hz
    for x in xi:
        lam += p.gamma_adapt * (T_s - lam) * p.c ** 2 * x * x / gain * dt
    return float(r.array("lambda_hat")[-1]), lam


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-margins", action="store_true", help="skip the lockstep margins (the slow part)")
    a = ap.parse_args()
    hold = lambda lam: ["controller.spasm.gamma_adapt=1e-12", f"controller.spasm.lambda_initial={lam}"]  # noqa: E731
    doublet = ["vehicle.model=first_order", "vehicle.first_order_T_s=0.2", "reference.profile.kind=doublet",
               "controller.spasm.epsilon=1.0"]
    runs = {
        **{("hold", c, eps, lam): (c, hold(lam) + [f"controller.spasm.epsilon={eps}"])
           for c, eps in (("case1", 1.0), ("case2", 0.1)) for lam in (0.0, 0.28, 0.4)},
        **{("doublet", g): ("case1", doublet + [f"controller.spasm.gamma_adapt={g}"]) for g in (0.2, 2.0, 10.0)},
        **{("fig4", c, pk): (c, FIG4 + ["controller.kind=lqr", f"predictor.kind={pk}"])
           for c in ("case1", "case2") for pk in ("none", "history")},
        **{("preview", ctl, pv, tot): ("case2", delays(tot) + [f"reference.preview={pv}"] + list(extra))
           for ctl, extra in (("SPASM ε=1.0", ["controller.spasm.epsilon=1.0"]), ("LQR", ["controller.kind=lqr"]))
           for pv in ("now", "hold") for tot in (0.0, 0.5, 1.0, 2.0)},
        **{("told", pv, told): ("case2", ["link.uplink_delay_s=0.1", "link.downlink_delay_s=0.4",
                                          f"reference.preview={pv}"]
                                + (["predictor.uplink_delay_s=0.4", "predictor.downlink_delay_s=0.1"] if told else []))
           for pv in ("hold", "now") for told in (False, True)},
        **{("offset", tot): ("case2", delays(tot)) for tot in (0.5, 1.0, 2.0, 4.0)},
    }
    with ProcessPoolExecutor(2) as ex:
        keys = list(runs)
        res = dict(zip(keys, ex.map(metrics, [runs[k] for k in keys])))
        lam = {eps: ex.submit(lambda_prediction, "case2", [f"controller.spasm.epsilon={eps}"], 0.307)
               for eps in (0.1, 1.0)}
        margins = {}
        if not a.skip_margins:
            mjobs = {(lab, dur): (sets + [f"sim.duration_s={dur}"],) for lab, sets in
                     (("LQR + none", LQR_NONE), ("stiff LQR + none", LQR_NONE + STIFF)) for dur in (20, 60)}
            margins = dict(zip(mjobs, ex.map(margin, mjobs.values())))
        lam = {k: v.result() for k, v in lam.items()}

    print("### LQR delay margins: linear analysis (`rps_gcs.control.linear_margin`, T̄ = 0.28 s)\n")
    print("| LQR | gain | linear delay margin [s] |\n|---|---|---|")
    print("\n".join(lqr_linear_margins()))
    if margins:
        print("\n### LQR + none, lockstep margin vs run length (`rps-sim margin ... --set sim.duration_s=D`)\n")
        print("| LQR | 20 s run | 60 s run |\n|---|---|---|")
        for lab in ("LQR + none", "stiff LQR + none"):
            print(f"| {lab} | {margins[(lab, 20)].margin_s:.2f} | {margins[(lab, 60)].margin_s:.2f} |")

    print("\n### λ̂ held fixed (γ = 1e-12): IAE [rad·s]\n")
    print("| case | ε | λ̂ = 0 | 0.28 | 0.4 |\n|---|---|---|---|---|")
    for c, eps in (("case1", 1.0), ("case2", 0.1)):
        print(f"| {c} | {eps} | " + " | ".join(f"{res[('hold', c, eps, v)]['iae_theta_rad_s']:.4f}"
                                              for v in (0.0, 0.28, 0.4)) + " |")
    print("\n### λ̂ in Case II: measured vs the boundary-layer law integrated along the run (T = 0.307 s)\n")
    print("| ε | λ̂(20 s) measured | predicted |\n|---|---|---|")
    for eps, (meas, pred) in lam.items():
        print(f"| {eps} | {meas:.4f} | {pred:.4f} |")
    print("\n### λ̂ → T: no delay, no uncertainty, first-order plant T = 0.2 s, doublet, ε = 1.0\n")
    print("| γ | λ̂(20 s) |\n|---|---|")
    for g in (0.2, 2.0, 10.0):
        print(f"| {g} | {res[('doublet', g)]['lambda_hat_final']:.4f} |")

    print("\n### The Fig. 4 LQR (q_θ = 6000, q_i = 800)\n")
    print("| case | predictor | status | IAE | n_yc p-p last 5 s [g] |\n|---|---|---|---|---|")
    for c in ("case1", "case2"):
        for pk in ("none", "history"):
            m = res[("fig4", c, pk)]
            print(f"| {c} | {pk} | {m['status']} | {m['iae_theta_rad_s']:.4f} | "
                  f"{m['n_yc_peak_to_peak_last_5s_g']:.2f} |")

    print("\n### preview = now vs hold, Case II delays split half/half; limit = IAE0 + 0.35·τ_up\n")
    print("| controller | total delay [s] | IAE now | IAE0 + 0.35·τ_up | now / limit | IAE hold |\n"
          "|---|---|---|---|---|---|")
    for ctl in ("SPASM ε=1.0", "LQR"):
        iae0 = res[("preview", ctl, "now", 0.0)]["iae_theta_rad_s"]
        for tot in (0.0, 0.5, 1.0, 2.0):
            now = res[("preview", ctl, "now", tot)]["iae_theta_rad_s"]
            lim = iae0 + 0.35 * tot / 2
            print(f"| {ctl} | {tot} | {now:.4f} | {lim:.4f} | {now / lim:.3f} | "
                  f"{res[('preview', ctl, 'hold', tot)]['iae_theta_rad_s']:.4f} |")
    print("\n### true link 0.1 up / 0.4 down; predictor told the truth or 0.4 / 0.1 (SPASM ε = 0.1)\n")
    print("| preview | told the truth | told 0.4 / 0.1 |\n|---|---|---|")
    for pv in ("hold", "now"):
        print(f"| {pv} | {res[('told', pv, False)]['iae_theta_rad_s']:.4f} | "
              f"{res[('told', pv, True)]['iae_theta_rad_s']:.4f} |")

    print("\n### Final offset vs horizon (SPASM ε = 0.1 + history)\n")
    slope = G_MPS2 / 246.0 * (1.0 - math.cos(0.35))
    print(f"model error g/V·(1 − cos 0.35) = {slope:.5f} rad per s of horizon\n")
    print("| total delay [s] | final error [rad] |\n|---|---|")
    hs = (0.5, 1.0, 2.0, 4.0)
    for h in hs:
        print(f"| {h} | {res[('offset', h)]['final_abs_error_rad']:.4f} |")
    fit = np.polyfit(hs, [res[("offset", h)]["final_abs_error_rad"] for h in hs], 1)
    print(f"\nfitted slope {fit[0]:.5f} rad/s, intercept {fit[1]:.4f} rad")


if __name__ == "__main__":
    main()
