"""Issue 28, item 9: a flight under a 65 kB junk flood at the vehicle, beside CPU hogs.

    .venv/bin/python bench/flood_flight.py --out out/flood_flight [--hogs 2] [--flights clean,flood]

The shipped configs and defaults (configs/gcs.toml, configs/emu.toml, the Case II link:
``delay 250ms`` each way in the emulator), no ``--realtime``: what a user runs. The vehicle
listens (udpin), the station sends to it (udpout). 8 s into each 40 s flight, one socket of
this script sends 65 000-byte random datagrams at the vehicle's port, 2 000 a second for 12 s
(1.56 GB). With ``--hogs N`` a ``stress-ng --cpu N`` runs beside every flight (Debian package
stress-ng). Measured from the processes' own records: the vehicle's command failsafes
(``core.failsafe_entries``), commands it accepted, its uplink-queue drops, the station's status,
IAE and failsafe events, and the host's load. Every loop is bounded in count and time. Prints
the JSON and writes it to OUT/flood_flight.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

from hostile_live import emu, exit_stats, gcs, paced, sigint_and_time  # a sibling; it puts the root on sys.path
from tests.support.procs import HOST, free_port, summary, wait_bound

FLIGHT_S = 40.0
FLOOD_AT_S, FLOOD_S, FLOOD_HZ, JUNK_BYTES = 8.0, 12.0, 2000.0, 65_000


def flood(port: int) -> dict:
    junk = [os.urandom(JUNK_BYTES) for _ in range(8)]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
    k, errors = [0], [0]

    def one():
        try:
            sock.sendto(junk[k[0] % 8], (HOST, port))
        except OSError:
            errors[0] += 1
        k[0] += 1

    t0 = time.monotonic()
    try:
        sent = paced(one, FLOOD_HZ, FLOOD_S, 20)
    finally:
        sock.close()
    return {"datagrams": sent, "bytes": sent * JUNK_BYTES, "send_errors": errors[0],
            "s": round(time.monotonic() - t0, 1)}


def fly(base: Path, flooded: bool) -> dict:
    pe = free_port()
    e = emu(base / "emu.log", f"udpin:{HOST}:{pe}", FLIGHT_S + 60.0)
    wait_bound(e, pe)
    g = gcs(base / "gcs", f"udpout:{HOST}:{pe}", FLIGHT_S)
    load = [os.getloadavg()[0]]
    res: dict = {}
    try:
        time.sleep(FLOOD_AT_S)
        if flooded:
            res["flood"] = flood(pe)
        load.append(os.getloadavg()[0])
        g.wait(timeout=FLIGHT_S + 60.0)
    finally:
        res["sigint_s"] = sigint_and_time(g, e)
    st, s = exit_stats(base / "emu.log"), summary(base / "gcs")
    core, io = st.get("core") or {}, st.get("io") or {}
    texts = [ev.get("text", "") for ev in s["events"]]
    res.update({
        "load_1min": [round(x, 2) for x in load],
        "vehicle_failsafe_entries": core.get("failsafe_entries"),
        "vehicle_commands_accepted": core.get("commands_accepted"),
        "vehicle_rx_datagrams": io.get("rx_datagrams"), "vehicle_rx_dropped_queue": io.get("rx_dropped_queue"),
        "vehicle_late_ms": st.get("late_ms"),
        "station_status": s["status"], "station_iae_theta_rad_s": round(s["iae_theta_rad_s"], 3),
        "station_final_abs_error_rad": s["final_abs_error_rad"], "station_ticks": s["ticks"],
        "station_failsafe_events": sum(t.startswith("failsafe") for t in texts),
        "station_vehicle_failsafe_events": sum(t.startswith("vehicle: failsafe") for t in texts),
        "station_time_in_status_s": s["health"]["time_in_status_s"],
    })
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/flood_flight")
    ap.add_argument("--hogs", type=int, default=0, help="CPU hogs beside each flight (stress-ng --cpu N)")
    ap.add_argument("--flights", default="clean,flood", help="comma list of clean,flood")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    hogs = None
    if a.hogs:
        if shutil.which("stress-ng") is None:
            print("flood_flight: --hogs needs stress-ng (apt-get install stress-ng)", file=sys.stderr)
            return 2
        hogs = subprocess.Popen(["stress-ng", "--cpu", str(a.hogs), "--timeout", "900s"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    res: dict = {"hogs": a.hogs, "started_unix_s": round(time.time(), 1), "flights": {}}
    try:
        for name in a.flights.split(","):
            res["flights"][name] = fly(out / name, name == "flood")
            print(json.dumps({name: res["flights"][name]["vehicle_failsafe_entries"]}), flush=True)
    finally:
        if hogs is not None:
            hogs.terminate()
            hogs.wait(timeout=10)
    text = json.dumps(res, indent=1, default=str)
    (out / "flood_flight.json").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
