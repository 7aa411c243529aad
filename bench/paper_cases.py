"""The paper's cases, every controller/predictor pair, control rates and delay margins.

    .venv/bin/python bench/paper_cases.py [--quick] > out/paper_cases.md

Prints the markdown tables that docs/results.md quotes (with this command).
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from rps_sim.config import load_sim_config
from rps_sim.lockstep import run
from rps_sim.margin import delay_margin
from rps_sim.metrics import compute

ROOT = Path(__file__).resolve().parents[1]
CASES = ["case1", "case2", "case3_short", "case3_long"]
PAIRS = [
    ("SPASM ε=0.1 (paper) + history", ["controller.kind=spasm", "predictor.kind=history"]),
    ("SPASM ε=0.1 (paper) + paper eq. 12", ["controller.kind=spasm", "predictor.kind=paper"]),
    ("SPASM ε=0.1 (paper) + none", ["controller.kind=spasm", "predictor.kind=none"]),
    ("SPASM ε=1.0 + history", ["controller.kind=spasm", "predictor.kind=history", "controller.spasm.epsilon=1.0"]),
    ("SPASM ε=1.0 + paper eq. 12", ["controller.kind=spasm", "predictor.kind=paper", "controller.spasm.epsilon=1.0"]),
    ("LQR + none", ["controller.kind=lqr", "predictor.kind=none"]),
    ("LQR + history", ["controller.kind=lqr", "predictor.kind=history"]),
]


def one(job):
    case, label, sets = job
    m = compute(run(load_sim_config(ROOT / "configs" / f"{case}.toml", sets)))
    return case, label, sets, m


def margin(job):
    label, sets = job
    r = delay_margin(str(ROOT / "configs" / "case2.toml"), sets, max_s=2.0, step_s=0.1, tol_s=0.01, criterion="settled")
    return label, sets, r


def fmt(m):
    lam = "–" if m["lambda_hat_final"] is None else f"{m['lambda_hat_final']:.3f}"
    return (f"{m['status']} | {m['iae_theta_rad_s']:.3f} | {m['final_abs_error_rad']:.4f} | "
            f"{m['max_abs_error_after_10s_rad']:.4f} | {m['n_yc_peak_to_peak_last_5s_g']:.3f} | "
            f"{m['n_yc_max_abs_g']:.2f} | {lam}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="skip the delay margins")
    ap.add_argument("--json", help="also write every metrics dict to this file")
    a = ap.parse_args()
    head = ("| case | controller + predictor | status | IAE [rad·s] | final abs err [rad] | max err after 10 s [rad] "
            "| n_yc p-p last 5 s [g] | max n_yc [g] | λ̂ final |\n|---|---|---|---|---|---|---|---|---|")
    jobs = [(c, label, sets) for c in CASES for label, sets in PAIRS]
    plant = [(c, f"{label} — first-order plant", sets + ["vehicle.model=first_order"])
             for c in ("case1", "case2") for label, sets in PAIRS[:2]]
    rates = [("case2", f"SPASM ε={eps} + history @ {r} Hz", ["station.control_rate_hz=%d" % r,
                                                            f"controller.spasm.epsilon={eps}"])
             for eps in (0.1, 1.0) for r in (50, 100, 200, 500)]
    with ProcessPoolExecutor(2) as ex:
        results = list(ex.map(one, jobs + plant + rates))
        print("### Cases I–III (nonlinear vehicle, 200 Hz station unless stated)\n")
        print(head)
        for case, label, sets, m in results[:len(jobs)]:
            print(f"| {case} | {label} | {fmt(m)} |")
        print("\n### The same controllers on the paper's own first-order plant (eq. 5)\n")
        print(head)
        for case, label, sets, m in results[len(jobs):len(jobs) + len(plant)]:
            print(f"| {case} | {label} | {fmt(m)} |")
        print("\n### Case II: station control rate\n")
        print(head)
        for case, label, sets, m in results[len(jobs) + len(plant):]:
            print(f"| {case} | {label} | {fmt(m)} |")
        if a.json:
            Path(a.json).write_text(json.dumps([r[3] for r in results], indent=1))
        if not a.quick:
            mjobs = [(label, sets) for label, sets in PAIRS if "none" not in label or "LQR" in label]
            mjobs.append(("LQR + none, q_theta=600, q_integral=80", ["controller.kind=lqr", "predictor.kind=none",
                                                                    "controller.lqr.q_theta=600",
                                                                    "controller.lqr.q_integral=80"]))
            print("\n### Delay margin (Case II uncertainties, delay split half/half, predictor told the true delay)\n")
            print("| controller + predictor | largest settled total delay [s] | first failure above it [s] "
                  "| status there | grid delays (0.1 s steps) that do not settle |")
            print("|---|---|---|---|---|")
            for label, sets, r in ex.map(margin, mjobs):
                ms = "none" if r.margin_s is None else f"{r.margin_s:.2f}"
                ff = "> 2.0" if r.first_failure_s is None else f"{r.first_failure_s:.2f}"
                grid = [d for d, st in r.trace if abs(d * 10 - round(d * 10)) < 1e-9]
                bad = [f"{d:.1f}" for d, st in r.trace if d in grid and st != "settled"]
                print(f"| {label} | {ms} | {ff} | {r.first_failure_status or '–'} | {', '.join(bad) or '–'} |")


if __name__ == "__main__":
    main()
