"""Delay margins as stability (docs/results.md, "Delay margins"): the linear criterion of
``rps-sim margin`` for the paper's settings (Case II uncertainties, 200 Hz station, delay split
half and half, the predictor told the true delay), each checked by two long nonlinear runs
(``--criterion long``'s judge, LONG_S s, a doublet about trim) just below and just above it.

``--mis-estimated``: instead, each controller's margin to a mis-estimated delay (``rps-sim margin
--fixed-predictor``: the predictor held at the config's nominal delay, 0.5 s on case2 and 0 on
case1, while the true link sweeps) beside its margin with the delay known, by the linear
criterion and by ``stable`` on 60 s runs; the held linear margin checked by long runs 0.1 s
below and above it.

    .venv/bin/python bench/stability_margins.py [--long-s 120] [--only NAME]
    .venv/bin/python bench/stability_margins.py --mis-estimated [--cases case2 case1] [--only NAME]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from rps_sim.margin import delay_margin, status_at

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
CASE = str(CONFIGS / "case2.toml")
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

FIG4 = ["controller.lqr.q_theta=6000", "controller.lqr.q_integral=800"]
CONTROLLERS = {  # --mis-estimated: the history predictor throughout
    "SPASM ε=0.1 (paper)": [],
    "SPASM ε=1.0 (configs/gcs.toml)": ["controller.spasm.epsilon=1.0"],
    "DSMC": ["controller.kind=dsmc"],
    "LQR (60, 8)": ["controller.kind=lqr"],
    "stiff LQR (6000, 800)": ["controller.kind=lqr"] + FIG4,
}
MIS_MAX_S, MIS_STEP_S = 5.0, 0.5


def _lower(r) -> str:
    """Where the loop is unstable below its stable range: the scan's lower edge."""
    if r.margin_s is None:
        return ""
    return f", stable from {r.stable_from_s:.2f}" if r.stable_from_s else ""


def mis_estimated(cases: list[str], only: list[str] | None, long_s: float) -> None:
    print("| case | controller | linear, delay known [s] | linear, predictor held [s] | long runs (held) "
          "below; above | stable 60 s, delay known [s] | stable 60 s, predictor held [s] | wall [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for case in cases:
        config = str(CONFIGS / f"{case}.toml")
        for name, sets in CONTROLLERS.items():
            if only and name not in only:
                continue
            t0 = time.time()
            cells = []
            for follow in (True, False):
                r = delay_margin(config, sets, max_s=MIS_MAX_S, step_s=MIS_STEP_S, tol_s=0.01, criterion="linear",
                                 follow_predictor=follow)
                cells.append(r.label if r.margin_s is None or not r.stable_from_s else
                             r.label.replace(", stable from", "; stable from"))
                held = r
            checks = []
            if held.margin_s is not None and not held.at_grid_end:
                share = 0.5
                for d in (held.margin_s - 0.1, held.first_failure_s + 0.1):
                    if d >= 0:
                        checks.append(f"{d:.2f} → {status_at(config, sets, d, share, False, 'long', long_s)}")
            cells.append("; ".join(checks) or "–")
            for follow in (True, False):
                r = delay_margin(config, sets + ["sim.duration_s=60"], max_s=MIS_MAX_S, step_s=MIS_STEP_S,
                                 tol_s=0.01, criterion="stable", follow_predictor=follow)
                bad = [f"{d:g}" for d, st in r.trace
                       if st != "settled" and abs(d / MIS_STEP_S - round(d / MIS_STEP_S)) < 1e-9]
                cells.append(r.label + (f" (grid not stable: {', '.join(bad)})" if bad else ""))
            print(f"| {case} | {name} | " + " | ".join(cells) + f" | {time.time() - t0:.0f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--long-s", type=float, default=120.0)
    ap.add_argument("--only", action="append")
    ap.add_argument("--mis-estimated", action="store_true",
                    help="the margin with the predictor held at the nominal delay (rps-sim margin --fixed-predictor)")
    ap.add_argument("--cases", nargs="+", default=["case2"], help="--mis-estimated: the configs/ cases")
    a = ap.parse_args()
    if a.mis_estimated:
        mis_estimated(a.cases, a.only, a.long_s)
        return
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
