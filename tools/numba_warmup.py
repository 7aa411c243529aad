"""Fills numba's on-disk cache of the fast engine (src/rps_sim/fast/__pycache__) before
the tests that run it: ``python -m tools.numba_warmup DONE_FILE`` runs a 2 s Case II through
``run`` and ``run_batch``, compiling the one kernel both use (lanes.lanes_kernel; its compile
time: docs/performance.md), then writes DONE_FILE, also when it failed (the tests then compile
what they need themselves).

tests/conftest.py starts it in the background when a session starts and the cache is not warm,
at the session's priority (at SCHED_IDLE it took 105 s on a loaded machine); the tests that run
the engine wait for DONE_FILE (fixture numba_warm). Without it the first tests to run the engine
compiled it in the middle of the run, a test's process and the campaign's Dask worker at once
(33 s and 41 s in a fresh clone's make test, 1 s and 2 s with the cache warm)."""

from __future__ import annotations

import sys
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def warm() -> None:
    from rps_sim.config import load_sim_config
    from rps_sim.fast import run, run_batch

    cfg = load_sim_config(ROOT / "configs" / "case2.toml", ["sim.duration_s=2"])
    run(cfg)
    run_batch([cfg, cfg], threads=1)  # one compiled kernel: the first-order plant is a branch in it


def main(done: Path) -> int:
    t0 = time.monotonic()
    try:
        warm()
        outcome = f"warm in {time.monotonic() - t0:.1f} s"
    except Exception:  # noqa: BLE001 - the tests compile on their own then; the reason is kept
        outcome = "failed:\n" + traceback.format_exc()
    done.write_text(outcome + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
