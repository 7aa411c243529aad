"""What the HUD and the 3D view cost: per frame, in the live station's tick, in recording size.

    .venv/bin/python bench/hud_cost.py [--duration 15] [--frames 1500]

1. Offline: ``Display.log_hud`` per frame (p50 / p99 / max, file sink) on a synthetic flight
   and the pure geometry alone (``hud_scene`` + ``world_scene``),
   and the recording's bytes per minute: the engineering scalars alone (14 entities at 50 Hz)
   and with the HUD at 25 Hz and at 50 Hz.
2. Live (bench/gcs_latency.py's flight: rps-gcs against rps-emu on 127.0.0.1, no link delay):
   tick compute and tick jitter p50 / p99 / max with the HUD off (display.hud_rate_hz = 0), at
   25 Hz and at the control rate, for control rates 50 and 100 Hz; run.rrd bytes per minute.
Prints JSON lines and the markdown tables for docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import _repo  # noqa: F401  (the repository root on sys.path: tests.support)
from tests.support.hud_frames import synthetic_frame


def offline(frames: int, tmp: Path) -> tuple[dict, list[dict]]:
    from rps_gcs.display.rerun_display import Display

    cost = []
    with Display(tmp / "cost.rrd") as d:
        for k in range(frames):
            f = synthetic_frame(k, 25.0)
            t0 = time.perf_counter()
            d.log_hud(f)
            cost.append(time.perf_counter() - t0)
    c = np.array(cost) * 1e3
    from rps_gcs.display.hud_geometry import hud_scene, world_scene

    geo = []
    for k in range(frames):
        f = synthetic_frame(k, 25.0)
        t0 = time.perf_counter()
        hud_scene(f), world_scene(f)
        geo.append(time.perf_counter() - t0)
    g = np.array(geo) * 1e3
    per_frame = {"frames": frames, "p50_ms": round(float(np.percentile(c, 50)), 3),
                 "p99_ms": round(float(np.percentile(c, 99)), 3), "max_ms": round(float(c.max()), 3),
                 "geometry_p50_ms": round(float(np.percentile(g, 50)), 3),
                 "geometry_p99_ms": round(float(np.percentile(g, 99)), 3)}
    sizes = []
    minute_s = 60.0
    scalars = ["fpa/ref", "fpa/predicted", "fpa/delayed", "ny/predicted", "ny/delayed", "ctrl/s", "ctrl/lambda_hat",
               "ctrl/n_yc", "link/telemetry_age_s", "link/uplink_s", "link/downlink_s", "link/loss", "fpa/truth",
               "ny/truth"]
    for hud_hz in (0.0, 25.0, 50.0):
        path = tmp / f"size_{hud_hz:g}.rrd"
        with Display(path, write_footer=False) as d:
            n = int(minute_s * 50)
            every = int(50 / hud_hz) if hud_hz else 0
            for k in range(n):
                t = k / 50.0
                d.log_scalars(t, {p: math.sin(t + i) for i, p in enumerate(scalars)})
                if every and k % every == 0:
                    d.log_hud(synthetic_frame(k, 50.0))
        sizes.append({"hud_rate_hz": hud_hz, "bytes_per_min": path.stat().st_size})
    return per_frame, sizes


def live(duration: float, tmp: Path, rates=(50, 100)) -> list[dict]:
    from gcs_latency import flight

    rows = []
    for rate in rates:
        for hud in (0.0, 25.0, float(rate)):
            out = tmp / f"live_{rate}_{hud:g}"
            s = flight(out, duration, [f"station.control_rate_hz={rate}", f"station.telemetry_rate_hz={rate}",
                                       f"display.hud_rate_hz={hud}"])
            t = s["timing"]
            size = (out / "run.rrd").stat().st_size
            row = {"control_rate_hz": rate, "hud_rate_hz": hud,
                   **{f"{k}_{q}_ms": round(1e3 * t[k][q], 3) for k in ("tick_compute_s", "tick_jitter_s")
                      for q in ("p50", "p99", "max")},
                   "gcs_cpu_pct": s["gcs_cpu_pct"], "overruns": s["control_tick_overruns"],
                   "rrd_bytes_per_min": round(size / duration * 60.0)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=15.0)
    ap.add_argument("--frames", type=int, default=1500)
    ap.add_argument("--skip-live", action="store_true")
    ap.add_argument("--rates", default="50,100", help="control rates of the live flights [Hz]")
    a = ap.parse_args()
    print(json.dumps({"loadavg_start": os.getloadavg()}))
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        per_frame, sizes = offline(a.frames, tmp)
        print(json.dumps({"log_hud": per_frame}))
        for s in sizes:
            print(json.dumps(s))
        rows = [] if a.skip_live else live(a.duration, tmp, [int(r) for r in a.rates.split(",")])
    print(json.dumps({"loadavg_end": os.getloadavg()}))
    print(f"\nlog_hud per frame (file sink, {per_frame['frames']} frames): p50 {per_frame['p50_ms']} ms, "
          f"p99 {per_frame['p99_ms']} ms, max {per_frame['max_ms']} ms; of which the geometry (hud_scene + "
          f"world_scene) p50 {per_frame['geometry_p50_ms']} ms, p99 {per_frame['geometry_p99_ms']} ms")
    print("\n| recording (50 Hz scalars, 14 entities) | bytes per minute |\n|---|---|")
    for s in sizes:
        what = "scalars only" if not s["hud_rate_hz"] else f"+ HUD and 3D view at {s['hud_rate_hz']:g} Hz"
        print(f"| {what} | {s['bytes_per_min'] / 1e6:.2f} MB |")
    if rows:
        print("\n| control rate | HUD rate | tick compute p50 / p99 / max [ms] | tick jitter p50 / p99 / max [ms] "
              "| gcs CPU [%] | overruns | run.rrd [MB/min] |\n|---|---|---|---|---|---|---|")
        for r in rows:
            hud = "off" if not r["hud_rate_hz"] else f"{r['hud_rate_hz']:g} Hz"
            print(f"| {r['control_rate_hz']} Hz | {hud} | {r['tick_compute_s_p50_ms']} / "
                  f"{r['tick_compute_s_p99_ms']} / "
                  f"{r['tick_compute_s_max_ms']} | {r['tick_jitter_s_p50_ms']} / {r['tick_jitter_s_p99_ms']} / "
                  f"{r['tick_jitter_s_max_ms']} | {r['gcs_cpu_pct']:.0f} | {r['overruns']} | "
                  f"{r['rrd_bytes_per_min'] / 1e6:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
