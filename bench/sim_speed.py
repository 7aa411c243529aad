"""Real-time factor of the lockstep simulation: 20 s of Case II, median of several runs.

    .venv/bin/python bench/sim_speed.py [--runs 5] [--config FILE] [--plant-only] [--set section.key=value ...]

--plant-only: the plant alone as the lockstep loop drives it (one ``advance(1)`` per plant step,
a ``sample()`` at the telemetry and control rates, the command held), no station, no links.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
from pathlib import Path

import time

import numpy as np

from rps_sim.config import load_sim_config
from rps_sim.lockstep import build_vehicle, run
from rps_vehicle_emu.vehicle.model import ResolvedUncertainty

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--config", default=str(ROOT / "configs" / "case2.toml"))
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--plant-only", action="store_true", help="the plant alone, no station or links")
    a = ap.parse_args()
    cfg = load_sim_config(a.config, a.sets)
    timed = [plant_times_s(cfg) if a.plant_only else (run(cfg).sim_wall_s, None) for _ in range(a.runs)]
    walls = [w for w, _ in timed]
    cpus = [c for _, c in timed if c is not None]
    dur = cfg.file.sim.duration_s
    med = statistics.median(walls)
    print(json.dumps({
        "config": Path(a.config).name, "overrides": a.sets, "plant_only": a.plant_only, "runs": a.runs, "sim_s": dur,
        "vehicle_model": cfg.file.vehicle.model,
        "plant_rate_hz": cfg.file.sim.plant_rate_hz, "control_rate_hz": cfg.file.station.control_rate_hz,
        "wall_s_median": round(med, 4), "wall_s_min": round(min(walls), 4),
        "realtime_factor_median": round(dur / med, 1), "python": platform.python_version(),
        # CPU time of this process: what the plant costs, less what the shared machine's other
        # work takes from it (plant-only runs)
        **({"cpu_s_median": round(statistics.median(cpus), 4),
            "realtime_factor_cpu_median": round(dur / statistics.median(cpus), 1)} if cpus else {}),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
    }))


def plant_times_s(cfg) -> tuple[float, float]:
    """(wall, CPU) time of the plant's share of one lockstep run (trim excluded)."""
    f = cfg.file
    vehicle = build_vehicle(cfg, ResolvedUncertainty.resolve(f.uncertainty, np.random.default_rng(f.sim.seed)))
    n_steps = round(f.sim.duration_s * f.sim.plant_rate_hz)
    every_tm = f.sim.plant_rate_hz // f.sim.telemetry_rate_hz
    every_tick = round(f.sim.plant_rate_hz / f.station.control_rate_hz)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for k in range(n_steps):
        if k % every_tm == 0 or k % every_tick == 0:
            vehicle.sample()
        vehicle.advance(1)
    return time.perf_counter() - wall0, time.process_time() - cpu0


if __name__ == "__main__":
    main()
