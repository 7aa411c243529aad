"""Delay margins as stability (docs/results.md, "Delay margins"): the linear criterion of
``rps-sim margin`` for the paper's settings (Case II uncertainties, 200 Hz station, delay split
half and half, the predictor told the true delay), each checked by two long nonlinear runs
(``--criterion long``'s judge, LONG_S s, a doublet about trim) just below and just above it.

    .venv/bin/python bench/stability_margins.py [--long-s 120] [--only NAME]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from rps_vehicle_emu.sim.margin import delay_margin, status_at

CASE = str(Path(__file__).resolve().parents[1] / "configs" / "case2.toml")
STIFF = ["controller.lqr.q_theta=600", "controller.lqr.q_integral=80"]
SCENARIOS = {  # name: (overrides, max delay, grid step)
    "LQR + none": (["controller.kind=lqr", "predictor.kind=none"], 3.0, 0.25),
    "stiff LQR + none": (["controller.kind=lqr", "predictor.kind=none"] + STIFF, 2.0, 0.25),
    "Fig. 4 LQR + none": (["controller.kind=lqr", "predictor.kind=none", "controller.lqr.q_theta=6000",
                           "controller.lqr.q_integral=800"], 1.0, 0.1),
    "LQR + history": (["controller.kind=lqr"], 4.0, 0.5),
    "SPASM ε=0.1 + history": ([], 4.0, 0.5),
    "DSMC + history": (["controller.kind=dsmc"], 4.0, 0.5),
    "DSMC + none": (["controller.kind=dsmc", "predictor.kind=none"], 2.0, 0.1),
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--long-s", type=float, default=120.0)
    ap.add_argument("--only", action="append")
    a = ap.parse_args()
    print("| loop | linear margin [s] | long run below: delay → status | long run above: delay → status | wall [s] |")
    print("|---|---|---|---|---|")
    for name, (sets, max_s, step) in SCENARIOS.items():
        if a.only and name not in a.only:
            continue
        t0 = time.time()
        r = delay_margin(CASE, sets, max_s=max_s, step_s=step, tol_s=0.01, criterion="linear")
        def long(d: float) -> str:
            return f"{d:.2f} → {status_at(CASE, sets, d, 0.5, True, 'long', a.long_s)}"

        below = [] if r.margin_s is None or r.margin_s < 0.1 else [long(r.margin_s - 0.1)]
        if r.stable_from_s or r.margin_s is None:  # where the linear loop is unstable at small delays
            below.insert(0, long(0.0))
        above = "–" if r.at_grid_end or r.first_failure_s is None else long(r.first_failure_s + 0.1)
        checks = ["; ".join(below) or "–", above]
        print(f"| {name} | {r.label} ({r.first_failure_status or 'stable'} above) | {checks[0]} | {checks[1]} "
              f"| {time.time() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main()
