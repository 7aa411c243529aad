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
        checks = []
        for d in ((r.margin_s or 0.0) - 0.1, None if r.at_grid_end else (r.first_failure_s or 0.0) + 0.1):
            if d is None or d < 0:
                checks.append("–")
                continue
            checks.append(f"{d:.2f} → {status_at(CASE, sets, d, 0.5, True, 'long', a.long_s)}")
        print(f"| {name} | {r.label} ({r.first_failure_status or 'stable'} above) | {checks[0]} | {checks[1]} "
              f"| {time.time() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main()
