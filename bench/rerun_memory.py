"""Where rps-gcs's slow memory growth lives: the station's Rerun logging alone, no station code.

Logs what a live station logs, at its rates, through rps_gcs.display.Display into a file sink
(no footer, as rps-gcs while flying) and samples the process's RssAnon; prints the slope over
the last two thirds of the run. Modes: ``hud`` (the HUD and 3D view at 25 Hz), ``scalars``
(20 scalar entities at 50 Hz), ``both``, ``nolog`` (the HUD geometry built, nothing logged).
``--flush`` flushes the recording once a second from a worker thread, as rps-gcs does (its
Outputs.flush); ``--trim`` calls glibc's malloc_trim(0) every 10 s; ``--tracemalloc`` prints the Python heap's
growth between 30 s and the end (the top entries), to tell a Python leak from a native one.

    .venv/bin/python bench/rerun_memory.py both --seconds 150 [--flush]
    MALLOC_ARENA_MAX=2 .venv/bin/python bench/rerun_memory.py both --seconds 150 --trim
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import json
import math
import tempfile
import time
import tracemalloc
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from rps_gcs.display import hud_geometry as hg
from rps_gcs.display.rerun_display import Display

HUD_HZ = 25


def anon_kib() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("RssAnon:"):
            return int(line.split()[1])
    return 0


def frame(now: float) -> hg.HudFrame:
    return hg.HudFrame(t_s=now, gamma_delayed_rad=0.1 * math.sin(now), pitch_rad=0.1, roll_rad=0.05,
                       gamma_pred_rad=0.12, gamma_cmd_rad=0.2, n_y_g=1.0 + 0.1 * math.sin(now), n_yc_g=1.1,
                       airspeed_mps=246 + math.sin(now), altitude_m=1000 + now, rtt_s=0.5, horizon_s=0.5,
                       age_s=0.25, silence_s=0.01, engaged=True, position_enu_m=(now * 246, 0.0, 1000 + now),
                       speed_mps=246.0)


def run(mode: str, seconds: float, trim: bool, trace: bool, rrd: Path, flush: bool = False) -> dict:
    libc = ctypes.CDLL("libc.so.6") if trim else None
    d = Display(rrd, write_footer=False, layout="both")
    pool = ThreadPoolExecutor(max_workers=1) if flush else None
    if mode == "nolog":
        d.rec.log = lambda *a, **k: None
    t0, k, rows, snap = time.monotonic(), 0, [], None
    while (now := time.monotonic() - t0) < seconds:
        if mode != "scalars":
            d.log_hud(frame(now))
        if mode in ("scalars", "both"):
            for j in range(2):  # 50 Hz of 20 scalars at the HUD's 25 Hz loop
                d.log_scalars(now + j * 0.02, {f"s/{i}": math.sin(now + i) for i in range(20)})
        k += 1
        if pool is not None and k % HUD_HZ == 0:
            pool.submit(d.flush)
        if k % (10 * HUD_HZ) == 0:
            if libc is not None:
                libc.malloc_trim(0)
            rows.append((now, anon_kib()))
        if trace and k == 30 * HUD_HZ:
            gc.collect()
            snap = tracemalloc.take_snapshot()
        time.sleep(max(0.0, k / HUD_HZ - (time.monotonic() - t0)))
    top = []
    if snap is not None:
        gc.collect()
        top = [f"{s.size_diff / 1024:+.1f} KiB at {s.traceback[-1]}"
               for s in tracemalloc.take_snapshot().compare_to(snap, "traceback")[:5]]
    if pool is not None:
        pool.shutdown(wait=True)
    d.close()
    r = np.array(rows, dtype=float)
    keep = r[:, 0] >= r[-1, 0] / 3
    return {"mode": mode, "trim": trim, "flush": flush,
            "slope_KiBps": round(float(np.polyfit(r[keep, 0], r[keep, 1], 1)[0]), 2),
            "anon_start_KiB": r[0, 1], "anon_end_KiB": r[-1, 1], "python_heap_top_growth": top}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("hud", "scalars", "both", "nolog"))
    ap.add_argument("--seconds", type=float, default=150.0)
    ap.add_argument("--trim", action="store_true")
    ap.add_argument("--tracemalloc", action="store_true")
    ap.add_argument("--flush", action="store_true")
    a = ap.parse_args()
    if a.tracemalloc:
        tracemalloc.start(6)
    with tempfile.TemporaryDirectory() as tmp:
        print(json.dumps(run(a.mode, a.seconds, a.trim, a.tracemalloc, Path(tmp) / "run.rrd", a.flush), indent=1))


if __name__ == "__main__":
    main()
