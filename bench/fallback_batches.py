"""The fast batch on the configurations it used to refuse: the crossover pilot model
(bench/pilot_campaign.toml's 36 scenarios) and the implicit eq. (12) (16 Case II scenarios over
the uplink delay), 20 s each, through ``fast.run_batch`` in one warm process.

    .venv/bin/python bench/fallback_batches.py [--repeats 3] [--threads 2]

run_batch runs on the reference loop what ``fast.supports`` refuses, so from an older checkout
(PYTHONPATH=OLD/src) the same command measures the fallback. Prints scenario-seconds per wall
second and run_batch's timings per repeat (docs/performance.md, "Campaigns").
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _repo import ROOT
from rps_sim.config import load_sim_config
from rps_sim.fast import run_batch

DURATION_S = 20.0


def pilot_configs() -> list:
    base = ["pilot.source=model", "pilot.model.lag_s=0.1", "controller.kind=direct", "predictor.kind=history",
            f"sim.duration_s={DURATION_S}"]
    return [load_sim_config(ROOT / "configs" / "case2.toml", base + [
        f"pilot.model.crossover_radps={w}", f"pilot.model.looks_at={look}", f"link.uplink_delay_s={d / 2}",
        f"link.downlink_delay_s={d / 2}"]) for w in (1.0, 1.5) for look in ("delayed", "quickened")
        for d in np.linspace(0.0, 2.0, 9)]


def implicit_configs() -> list:
    return [load_sim_config(ROOT / "configs" / "case2.toml", ["predictor.kind=paper_implicit",
                                                              f"sim.duration_s={DURATION_S}",
                                                              f"link.uplink_delay_s={d}"])
            for d in np.linspace(0.1, 0.4, 16)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed batches of each set (default 3)")
    ap.add_argument("--threads", type=int, default=2, help="run_batch's threads (default 2)")
    a = ap.parse_args()
    for name, cfgs in (("pilot model", pilot_configs()), ("paper_implicit", implicit_configs())):
        run_batch(cfgs[:1], threads=1)  # the kernel loaded (or compiled) before the timing
        for _ in range(a.repeats):
            timings: dict = {}
            t0 = time.perf_counter()
            run_batch(cfgs, threads=a.threads, timings=timings)
            wall = time.perf_counter() - t0
            print(f"{name}: {len(cfgs)} x {DURATION_S:g} s in {wall:.3f} s, {len(cfgs) * DURATION_S / wall:.0f} "
                  f"scenario-s per wall s", {k: round(v, 3) for k, v in timings.items()}, flush=True)


if __name__ == "__main__":
    main()
