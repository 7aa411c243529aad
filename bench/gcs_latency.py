"""Ground-station timing with Rerun logging on, against the real emulator on loopback.

    .venv/bin/python bench/gcs_latency.py [--duration 15]

- tick compute: control tick start -> command datagram handed to the socket (p50/p99/max)
- sample to command: telemetry datagram in -> the first command computed from it leaves
  (includes the wait for the next fixed-rate tick: up to one control period)
- tick jitter: control tick start minus its deadline
- CPU per process (psutil, % of one core)
- telemetry ingest: samples/s received against the rate requested, stepped up
Prints JSON lines and a markdown table for docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import psutil

import _repo  # noqa: F401  (the repository root on sys.path: tests.support)
from tests.support.procs import free_port, start_emu, start_gcs, stop


def flight(out: Path, duration: float, sets: list[str], link: str = "delay 0ms", extra: tuple[str, ...] = ()) -> dict:
    """One flight; ``extra``: arguments for both processes (e.g. ``--realtime``)."""
    port = free_port()
    gcs = start_gcs(out, port, duration, *sets, extra=extra)
    time.sleep(0.3)
    emu = start_emu(out / "emu.log", port, duration + 5, link, link, extra=extra)
    pg, pe = psutil.Process(gcs.pid), psutil.Process(emu.pid)
    time.sleep(3.0)  # engaged, streams at rate
    pg.cpu_percent(None), pe.cpu_percent(None)
    time.sleep(max(duration - 5.0, 1.0))
    cpu = {"gcs_cpu_pct": pg.cpu_percent(None), "emu_cpu_pct": pe.cpu_percent(None)}
    try:
        gcs.wait(timeout=duration + 30)
    finally:
        stop(gcs, emu)
    s = json.loads((out / "summary.json").read_text())
    s.update(cpu)
    return s


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=15.0)
    a = ap.parse_args()
    rows, ingest = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for rate in (50, 100):
            s = flight(Path(tmp) / f"r{rate}", a.duration, [f"station.control_rate_hz={rate}",
                                                            f"station.telemetry_rate_hz={rate}"])
            t = s["timing"]
            row = {"control_rate_hz": rate, **{f"{k}_{q}_ms": round(1e3 * t[k][q], 3)
                                                for k in t for q in ("p50", "p99", "max")},
                   "gcs_cpu_pct": s["gcs_cpu_pct"], "emu_cpu_pct": s["emu_cpu_pct"],
                   "overruns": s["control_tick_overruns"]}
            rows.append(row)
            print(json.dumps(row), flush=True)
        for tel in (50, 100, 200, 400):
            s = flight(Path(tmp) / f"t{tel}", 10.0, [f"station.telemetry_rate_hz={tel}"])
            by = s["counters"]["by_type"]
            got = by.get("HIGHRES_IMU", 0)
            # the first ~0.6 s run at the emulator's default 1 Hz until the interval request lands
            row = {"requested_hz": tel, "received_imu_per_s": round(got / 10.0, 1),
                   "samples_used": s["telemetry_samples"], "imu_frames": got, "rx_bad": s["counters"]["rx_bad"],
                   "gcs_cpu_pct": s["gcs_cpu_pct"]}
            ingest.append(row)
            print(json.dumps(row), flush=True)
    print("\n| control rate | tick compute p50 / p99 / max [ms] | telemetry in → command out p50 / p99 / max [ms] "
          "| tick jitter p50 / p99 / max [ms] | CPU gcs / emu [% of a core] |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['control_rate_hz']} Hz | {r['tick_compute_s_p50_ms']} / {r['tick_compute_s_p99_ms']} / "
              f"{r['tick_compute_s_max_ms']} | {r['sample_to_command_s_p50_ms']} / {r['sample_to_command_s_p99_ms']} / "
              f"{r['sample_to_command_s_max_ms']} | {r['tick_jitter_s_p50_ms']} / {r['tick_jitter_s_p99_ms']} / "
              f"{r['tick_jitter_s_max_ms']} | {r['gcs_cpu_pct']:.0f} / {r['emu_cpu_pct']:.0f} |")
    print("\n| requested telemetry rate | HIGHRES_IMU received [/s, 10 s run] | samples used / IMU frames | rx_bad "
          "| gcs CPU [%] |\n|---|---|---|---|---|")
    for r in ingest:
        print(f"| {r['requested_hz']} Hz | {r['received_imu_per_s']} | {r['samples_used']} / {r['imu_frames']} | "
              f"{r['rx_bad']} | {r['gcs_cpu_pct']:.0f} |")


if __name__ == "__main__":
    main()
