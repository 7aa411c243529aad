"""The real-time mode (``--realtime``) against an idle and a loaded host, side by side in one run.

    .venv/bin/python bench/realtime_load.py [--duration 10] [--hog stress-ng|python] [--only netem,emu,gcs,gc]

For each condition (idle; two CPU-bound processes of normal priority, ``stress-ng --cpu 2`` or
two Python busy loops) and each measurement, one run at normal priority and one with
``--realtime``, back to back:
- rps-netem: scheduling lateness (the relay's sendto minus the model's due time) of every
  packet at 200 and 2000 packets/s, uplink only, ``delay 100ms``;
- rps-emu: plant-tick lateness at 500 Hz (its exit stats);
- rps-gcs: control-tick compute and lateness (jitter) at 50 and 200 Hz, telemetry at the
  control rate, the Rerun recording on, against rps-emu (same mode) on 127.0.0.1;
- gc (idle only): rps-gcs at 200 Hz in the real-time mode with and without ``gc.freeze()``,
  the garbage collector's pauses after start-up timed by ``gc.callbacks``.
Each row records the 1-minute load average when it started (the hogs add ~2). Prints JSON
lines, then a markdown table for docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _repo  # noqa: F401  (the repository root on sys.path: tests.support)
from gcs_latency import flight
from link_scheduling import Receiver, RelayProc, pace
from tests.support.procs import CONFIGS, free_port, start_emu, stop

RT = ("--realtime", "20")
HOG_LOOP = "while True: pass"


def loadavg() -> float:
    return round(os.getloadavg()[0], 2)


def start_hogs(kind: str) -> list[subprocess.Popen]:
    if kind == "stress-ng" and shutil.which("stress-ng"):
        return [subprocess.Popen(["stress-ng", "--cpu", "2", "--cpu-method", "matrixprod", "--quiet"])]
    return [subprocess.Popen([sys.executable, "-c", HOG_LOOP]) for _ in range(2)]


def netem(rate_hz: float, duration_s: float, rt: bool) -> dict:
    r = RelayProc("delay 100ms", "", "select", rt)
    rx = Receiver(r.sink)
    rx.start()
    n = pace([(r.client, r.listen)], rate_hz, duration_s)
    time.sleep(0.4)
    rx.stop_flag = True
    stats = r.stop()
    return {"late_ms": stats["uplink"]["sched_error_ms"], "sent": n, "received": rx.count,
            "mode": stats["realtime"]["policy"]}


def emu(duration_s: float, rt: bool) -> dict:
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "emu.log"
        p = start_emu(log, sink.getsockname()[1], duration_s, "delay 0ms", "delay 0ms", extra=RT if rt else ())
        try:
            p.wait(timeout=duration_s + 60)
        finally:
            stop(p)
            sink.close()
        lines = [json.loads(x) for x in log.read_text().splitlines() if x.startswith("{")]
    final = next(s for s in reversed(lines) if s.get("event") == "exit")
    return {"late_ms": final["late_ms"], "overruns": final["overruns"], "cpu_pct": final["cpu_pct"],
            "mode": final["realtime"]["policy"]}


def gcs(rate_hz: int, duration_s: float, rt: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        s = flight(Path(tmp) / "f", duration_s, [f"station.control_rate_hz={rate_hz}",
                                                 f"station.telemetry_rate_hz={rate_hz}"], extra=RT if rt else ())
    t = s["timing"]
    ms = {q: round(1e3 * t["tick_compute_s"][q], 3) for q in ("p50", "p99", "max")}
    return {"late_ms": t["tick_late_ms"], "compute_ms": ms, "overruns": s["control_tick_overruns"],
            "gcs_cpu_pct": s["gcs_cpu_pct"], "mode": (s["realtime"] or {}).get("policy")}


GC_WRAPPER = """
import gc, json, sys, time
import rps_gcs.realtime as rt
if sys.argv[1] == "nofreeze":
    rt.RealtimeMode._freeze_gc = lambda self: None
pauses, t0, on = [], [0.0], [False]
enter = rt.enter_realtime
def entered(*a, **k):  # the pauses of the hot loop only, not of start-up
    mode = enter(*a, **k)
    on[0] = True
    return mode
rt.enter_realtime = entered
def cb(phase, info):
    if phase == "start":
        t0[0] = time.perf_counter()
    elif on[0]:
        pauses.append((info["generation"], time.perf_counter() - t0[0]))
gc.callbacks.append(cb)
from rps_gcs.cli import main
main(sys.argv[2:])
by = {g: sorted(d for gg, d in pauses if gg == g) for g in (0, 1, 2)}
print("GC " + json.dumps({g: {"n": len(v), "max_ms": round(1e3 * v[-1], 3) if v else None,
                              "total_ms": round(1e3 * sum(v), 1)} for g, v in by.items()}))
"""


def gc_pauses(freeze: bool, duration_s: float) -> dict:
    """rps-gcs at 200 Hz, real-time mode, with or without gc.freeze: the collector's pauses."""
    with tempfile.TemporaryDirectory() as tmp:
        out, port = Path(tmp), free_port()
        args = [sys.executable, "-c", GC_WRAPPER, "freeze" if freeze else "nofreeze", "--config",
                str(CONFIGS / "gcs.toml"), "--connect", f"udpin:127.0.0.1:{port}", "--out", str(out),
                "--duration", str(duration_s), "--set", "station.control_rate_hz=200",
                "--set", "station.telemetry_rate_hz=200", *RT]
        g = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        time.sleep(0.3)
        e = start_emu(out / "emu.log", port, duration_s + 5, "delay 0ms", "delay 0ms", extra=RT)
        try:
            text = g.communicate(timeout=duration_s + 60)[0]
        finally:
            stop(g, e)
        s = json.loads((out / "summary.json").read_text())
    line = next(x for x in text.splitlines() if x.startswith("GC "))
    return {"gc": json.loads(line[3:]), "late_ms": s["timing"]["tick_late_ms"],
            "compute_ms": {q: round(1e3 * s["timing"]["tick_compute_s"][q], 3) for q in ("p50", "p99", "max")}}


FULL_COLLECTION = """
import gc, json, sys, time
import pymavlink.dialects.v20.common, rps_gcs.display.rerun_display, rps_gcs.process  # a started station's heap
gc.collect()
if sys.argv[1] == "freeze":
    gc.freeze()
ts = []
for _ in range(20):
    t = time.perf_counter()
    gc.collect(2)
    ts.append(time.perf_counter() - t)
ts.sort()
print(json.dumps({"tracked": len(gc.get_objects()), "frozen": gc.get_freeze_count(),
                  "median_ms": round(1e3 * ts[10], 3), "max_ms": round(1e3 * ts[-1], 3)}))
"""


def full_collection(freeze: bool) -> dict:
    """What one full (generation 2) collection costs with the station's start-up heap."""
    p = subprocess.run([sys.executable, "-c", FULL_COLLECTION, "freeze" if freeze else "nofreeze"],
                       capture_output=True, text=True, timeout=120, check=True)
    return json.loads(p.stdout.splitlines()[-1])


def measurements(only: set[str], d: float) -> list[tuple[str, object]]:
    m = []
    if "netem" in only:
        m += [("rps-netem 200 packets/s", lambda rt: netem(200, d, rt)),
              ("rps-netem 2000 packets/s", lambda rt: netem(2000, d, rt))]
    if "emu" in only:
        m += [("rps-emu plant 500 Hz", lambda rt: emu(d, rt))]
    if "gcs" in only:
        m += [("rps-gcs 50 Hz", lambda rt: gcs(50, d + 4, rt)), ("rps-gcs 200 Hz", lambda rt: gcs(200, d + 4, rt))]
    return m


def cell(e: dict | None) -> str:
    return "-" if not e or e.get("p50") is None else f"{e['p50']} / {e['p99']} / {e['max']} (min {e['min']})"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="seconds per row (rps-gcs: +4 s to engage)")
    ap.add_argument("--hog", choices=["stress-ng", "python"], default="stress-ng")
    ap.add_argument("--only", default="netem,emu,gcs,gc")
    a = ap.parse_args()
    only = set(a.only.split(","))
    print(json.dumps({"event": "start", "loadavg": os.getloadavg(), "cpus": os.cpu_count(),
                      "hog": a.hog if shutil.which("stress-ng") or a.hog == "python" else "python"}), flush=True)
    rows = []
    for condition in ("idle", "loaded"):
        hogs = start_hogs(a.hog) if condition == "loaded" else []
        try:
            time.sleep(2.0 if hogs else 0.0)
            for name, run in measurements(only, a.duration):
                for rt in (False, True):
                    row = {"what": name, "condition": condition, "realtime": rt, "loadavg_1min": loadavg(),
                           **run(rt)}
                    rows.append(row)
                    print(json.dumps(row), flush=True)
        finally:
            for h in hogs:
                h.terminate()
                h.wait(timeout=10)
    gc_rows = []
    if "gc" in only:
        for freeze in (False, True):
            row = {"freeze": freeze, "loadavg_1min": loadavg(), **gc_pauses(freeze, a.duration + 4),
                   "full_collection": full_collection(freeze)}
            gc_rows.append(row)
            print(json.dumps(row), flush=True)
    print("\n| what | host | mode asked → read back | load (1 min) | late p50 / p99 / max [ms] | tick compute "
          "p50 / p99 / max [ms] |\n|---|---|---|---|---|---|")
    for r in rows:
        asked = "--realtime 20" if r["realtime"] else "normal"
        comp = r.get("compute_ms")
        comp = f"{comp['p50']} / {comp['p99']} / {comp['max']}" if comp else ""
        print(f"| {r['what']} | {r['condition']} | {asked} → {r['mode']} | {r['loadavg_1min']} | "
              f"{cell(r['late_ms'])} | {comp} |")
    if gc_rows:
        print("\n| rps-gcs 200 Hz, --realtime | load | GC pauses after start-up gen0 / gen1 / gen2: n, max [ms] | "
              "late p50 / p99 / max [ms] | tick compute p50 / p99 / max [ms] | one full collection: objects "
              "scanned, median / max [ms] |\n|---|---|---|---|---|---|")
        for r in gc_rows:
            g = r["gc"]
            pauses = " / ".join(f"{g[k]['n']}, {g[k]['max_ms']}" for k in ("0", "1", "2"))
            c = r["compute_ms"]
            f = r["full_collection"]
            print(f"| {'gc.freeze()' if r['freeze'] else 'no freeze'} | {r['loadavg_1min']} | {pauses} | "
                  f"{cell(r['late_ms'])} | {c['p50']} / {c['p99']} / {c['max']} | {f['tracked']}, "
                  f"{f['median_ms']} / {f['max_ms']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
