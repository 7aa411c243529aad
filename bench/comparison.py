"""Controllers × predictors × delays on Case II: IAE with both previews, n_yc activity, margins.

    .venv/bin/python bench/comparison.py [--no-margins] [--json out/comparison.json] > out/comparison.md

Case II uncertainties, the delay split half up / half down, the predictor told the true delay,
200 Hz station. Margins: `rps-sim margin --criterion stable` on 60 s runs, 0–5 s in 0.5 s
steps then bisection to 0.05 s (≈ 25 min on 2 cores; the tables alone ≈ 4 min).
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from rps_sim.config import load_sim_config
from rps_sim.lockstep import run
from rps_sim.margin import delay_margin
from rps_sim.metrics import compute

ROOT = Path(__file__).resolve().parents[1]
CASE = str(ROOT / "configs" / "case2.toml")
CONTROLLERS = [
    ("SPASM ε=0.1 (paper)", ["controller.kind=spasm"]),
    ("SPASM ε=1.0", ["controller.kind=spasm", "controller.spasm.epsilon=1.0"]),
    ("LQR", ["controller.kind=lqr"]),
    ("DSMC (rps)", ["controller.kind=dsmc"]),
]
PREDICTORS = ["none", "paper", "paper_implicit", "history", "smith", "filtered_smith"]
DELAYS = [0.5, 1.0, 2.0]


def one(job):
    sets, = job
    r = run(load_sim_config(CASE, sets))
    m = compute(r)
    n_yc = r.array("u_g")
    m["n_yc_total_variation_g"] = float(np.sum(np.abs(np.diff(n_yc))))
    return m


def margin(job):
    sets, = job
    r = delay_margin(CASE, sets + ["sim.duration_s=60"], max_s=5.0, step_s=0.5, tol_s=0.05, criterion="stable")
    return r.margin_s, r.trace


def stable_up_to(trace) -> float | None:
    """The largest delay below which every tried delay was stable (the conservative margin)."""
    top = None
    for d, st in sorted(trace):
        if st != "settled":
            break
        top = d
    return top


def margin_cells(margin_s, trace) -> list[str]:
    cons = stable_up_to(trace)
    grid_bad = [f"{d:g}" for d, st in trace if st != "settled" and abs(d / 0.5 - round(d / 0.5)) < 1e-9]
    fmt = lambda v: "none" if v is None else ("≥ 5.0" if v >= 5.0 - 1e-9 else f"{v:.2f}")  # noqa: E731
    return [fmt(cons), fmt(margin_s), ", ".join(grid_bad) or "–"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-margins", action="store_true")
    ap.add_argument("--margins-only", action="store_true")
    ap.add_argument("--json", help="also write every result to this file")
    a = ap.parse_args()
    pairs = [(c, cs, p) for c, cs in CONTROLLERS for p in PREDICTORS]
    jobs = {(c, p, d, pv): cs + [f"predictor.kind={p}", f"link.uplink_delay_s={d / 2}",
                                 f"link.downlink_delay_s={d / 2}", f"reference.preview={pv}"]
            for c, cs, p in pairs for d in DELAYS for pv in ("hold", "now")}
    with ProcessPoolExecutor(2) as ex:
        res = {} if a.margins_only else dict(zip(jobs, ex.map(one, [(v,) for v in jobs.values()])))
        margins = {}
        if not a.no_margins:
            mj = {(c, p): (cs + [f"predictor.kind={p}"],) for c, cs, p in pairs}
            margins = dict(zip(mj, ex.map(margin, mj.values())))
    if res:
        print_runs(pairs, res)
    if margins:
        print("\n| controller | predictor | stable from 0 up to [s] | largest stable delay [s] "
              "| grid delays (0.5 s steps) not stable |\n|---|---|---|---|---|")
        for c, _, p in pairs:
            print(f"| {c} | {p} | " + " | ".join(margin_cells(*margins[(c, p)])) + " |")
    if a.json:
        Path(a.json).write_text(json.dumps({"runs": [{"key": list(k), **v} for k, v in res.items()],
                                            "margins": [{"key": list(k), "margin_s": v[0], "trace": v[1]}
                                                        for k, v in margins.items()]}, indent=1, default=str))


def print_runs(pairs, res) -> None:
    print("| controller | predictor | delay [s] | status | IAE hold [rad·s] | IAE now [rad·s] | n_yc p-p last 5 s [g] "
          "| n_yc total variation [g] | max n_yc [g] |\n|---|---|---|---|---|---|---|---|---|")
    for c, _, p in pairs:
        for d in DELAYS:
            h, n = res[(c, p, d, "hold")], res[(c, p, d, "now")]
            print(f"| {c} | {p} | {d} | {h['status']} | {h['iae_theta_rad_s']:.3f} | {n['iae_theta_rad_s']:.3f} | "
                  f"{h['n_yc_peak_to_peak_last_5s_g']:.3f} | {h['n_yc_total_variation_g']:.1f} | "
                  f"{h['n_yc_max_abs_g']:.2f} |")


if __name__ == "__main__":
    main()
