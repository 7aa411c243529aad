"""Real-time factor of the lockstep simulation: 20 s of Case II, median of several runs.

    .venv/bin/python bench/sim_speed.py [--runs 5] [--set section.key=value ...]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
from pathlib import Path

from rps_vehicle_emu.sim.config import load_sim_config
from rps_vehicle_emu.sim.lockstep import run

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--config", default=str(ROOT / "configs" / "case2.toml"))
    ap.add_argument("--set", dest="sets", action="append", default=[])
    a = ap.parse_args()
    cfg = load_sim_config(a.config, a.sets)
    walls = [run(cfg).sim_wall_s for _ in range(a.runs)]
    dur = cfg.file.sim.duration_s
    med = statistics.median(walls)
    print(json.dumps({
        "config": Path(a.config).name, "overrides": a.sets, "runs": a.runs, "sim_s": dur,
        "plant_rate_hz": cfg.file.sim.plant_rate_hz, "control_rate_hz": cfg.file.station.control_rate_hz,
        "wall_s_median": round(med, 4), "wall_s_min": round(min(walls), 4),
        "realtime_factor_median": round(dur / med, 1), "python": platform.python_version(),
        "cpus": os.cpu_count(),
    }))


if __name__ == "__main__":
    main()
