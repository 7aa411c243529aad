"""A long live flight on a busy machine: does the station ever fly a sample older than its bound?

rps-emu and rps-gcs with the shipped configs (configs/emu.toml, configs/gcs.toml: what make demo
runs) on 127.0.0.1 for --minutes, optionally beside `stress-ng --cpu N` (Debian's stress-ng), then
read back what the station did:

- from run.rrd, every control tick's command and the age of the sample it flew (on the vehicle's
  clock): the oldest sample any command other than the 1 g hold was computed from, against the
  bound (summary.json's sample_age_bound_s);
- from summary.json, the time in each status (flying, stale telemetry, station overloaded, ...),
  the samples dropped as backlog or over the age bound, the tick lateness, the whole-flight status.

    .venv/bin/python bench/own_time.py --minutes 20 --hogs 2 --out out/own-time
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path


from _repo import ROOT  # the repository root, put on sys.path: tests.support
from tests.support.procs import free_port, start_emu, start_gcs, stop, wait_bound


def loadavg() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def fly(out: Path, minutes: float, hogs: int) -> dict:
    stress = None
    if hogs:
        if shutil.which("stress-ng") is None:
            raise SystemExit("own_time.py: --hogs needs stress-ng (Debian: apt-get install stress-ng)")
        stress = subprocess.Popen(["stress-ng", "--cpu", str(hogs), "--quiet"], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
    duration_s = minutes * 60.0
    port = free_port()
    t0, load0 = time.strftime("%H:%M:%S", time.gmtime()), loadavg()
    gcs = start_gcs(out, port, duration_s)
    try:
        wait_bound(gcs, port, timeout_s=60.0)
        emu = start_emu(out / "emu.log", port, duration_s + 30.0)
        gcs.wait(timeout=duration_s + 300.0)
    finally:
        load1 = loadavg()
        stop(gcs, locals().get("emu"))
        if stress is not None:
            stress.terminate()
            stress.wait(timeout=30)
    return {"utc_start": t0, "load_start": load0, "load_end": load1}


def analyse(out: Path) -> dict:
    from rps_gcs.display.rerun_display import read_series

    s = json.loads((out / "summary.json").read_text())
    _, age = read_series(out / "run.rrd", "/link/sample_age_s")
    _, n_yc = read_series(out / "run.rrd", "/ctrl/n_yc")
    n = min(len(age), len(n_yc))
    age, n_yc = age[:n], n_yc[:n]
    flown = n_yc != 1.0
    t = s["timing"]
    return {
        "ticks": s["ticks"], "ticks_flown": int(flown.sum()), "ticks_held": int((~flown).sum()),
        "oldest_sample_flown_s": float(age[flown].max()) if flown.any() else None,
        "sample_age_bound_s": s["sample_age_bound_s"],
        "never_flew_over_bound": bool(not flown.any() or age[flown].max() <= s["sample_age_bound_s"]),
        "time_in_status_s": s["health"]["time_in_status_s"], "episodes": s["health"]["episodes"],
        "samples": s["telemetry_samples"], "backlog_dropped": s["backlog_dropped"],
        "samples_over_age": s["samples_over_age"], "stale_ticks": s["stale_ticks"],
        "tick_late_ms": t["tick_late_ms"], "datagram_read_late_s": t["datagram_read_late_s"],
        "status": s["status"], "status_profile": s["status_profile"], "flight_windows": s["flight_windows"]["count"],
        "rrd_mb": round((out / "run.rrd").stat().st_size / 1e6, 1),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=20.0)
    ap.add_argument("--hogs", type=int, default=2, help="stress-ng --cpu N beside the flight (0: none)")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "own-time")
    ap.add_argument("--analyse-only", action="store_true", help="read an earlier flight in --out")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    run = {} if a.analyse_only else fly(a.out, a.minutes, a.hogs)
    res = {"minutes": a.minutes, "hogs": a.hogs, "cpus": os.cpu_count(), **run, **analyse(a.out)}
    print(json.dumps(res, indent=2))
    (a.out / "own_time.json").write_text(json.dumps(res, indent=2) + "\n")
    return 0 if res["never_flew_over_bound"] else 1


if __name__ == "__main__":
    sys.exit(main())
