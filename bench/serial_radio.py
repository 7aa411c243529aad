"""Issue 31, item 6: which telemetry rates fit a 57 600 baud radio, and what a full buffer costs.

    .venv/bin/python bench/serial_radio.py --out out/serial_radio [--flight-s 30] [--rates 10,20,25,40,50]

Each flight: rps-emu -> a pty pair joined by socat -> rps-gcs, the shipped configs (Case II), the
radio in the emulator both ways (tests/support/serial_link.py: ``delay 250ms rate 46kbit limit
N``, 5 750 B/s each way). First the station as a user runs it (it fits its telemetry to the
port's baud), then with the budget lifted (``link.bandwidth_Bps=1e9``) and the rate forced
(``station.telemetry_rate_hz``) at each of ``--rates`` through a 64-frame buffer, and 50 Hz
through a 1 000-frame one. Measured from the processes' own records: bytes/s received, samples/s,
the downlink delay the station measured (against the 0.25 s configured), the emulator's radio
frames dropped at its limit, status and IAE. One flight at a time; every wait is bounded. Prints
the JSON and writes it to OUT/serial_radio.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import _repo  # noqa: F401 - the repository root on sys.path
from tests.support.procs import emu_stats, finish
from tests.support.serial_link import RADIO_RATE, fly_over_radio, pty_pair, socat


def one(base: Path, name: str, flight_s: float, limit: int, rate_hz: float | None) -> dict:
    sets = () if rate_hz is None else ("link.bandwidth_Bps=1e9", f"station.telemetry_rate_hz={rate_hz:g}")
    out = base / name
    with pty_pair(out) as (vehicle, station):
        gcs = fly_over_radio(out, vehicle, station, flight_s, f"delay 250ms {RADIO_RATE} limit {limit}", sets)
        s = finish(gcs, flight_s + 90)
        emu = emu_stats(gcs.emu.log) or {}
    lb, down = s["link_budget"], emu.get("links", {}).get("downlink", {})
    t_s = emu.get("t_s") or 1.0
    return {"flight": name, "buffer_frames": limit, "asked_hz": lb["rate_hz"], "fitted": rate_hz is None,
            "planned_Bps": round(lb["telemetry_Bps"]), "rx_Bps": round(lb["rx_Bps"]),
            "samples_per_s": round(lb["samples_per_s"], 1),
            "emu_frames_offered_per_s": round(down.get("sent", 0) / t_s, 1),
            "radio_dropped_frames": down.get("dropped_limit"),
            "radio_dropped_share": round(down.get("dropped_limit", 0) / max(down.get("sent", 1), 1), 3),
            "measured_downlink_s": s["measured_downlink_s"], "measured_uplink_s": s["measured_uplink_s"],
            "samples_over_age": s["samples_over_age"], "status": s["status"],
            "iae_theta_rad_s": s["iae_theta_rad_s"], "station_tx_bytes_dropped": lb["tx_bytes_dropped"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/serial_radio"))
    ap.add_argument("--flight-s", type=float, default=30.0)
    ap.add_argument("--rates", default="10,20,25,40,50")
    args = ap.parse_args()
    if socat() is None:
        print("serial_radio: needs socat (apt-get install socat)", file=sys.stderr)
        return 2
    flights = [("fitted", 64, None)] + [(f"forced_{r}hz", 64, float(r)) for r in args.rates.split(",")]
    flights.append(("forced_50hz_deep_buffer", 1000, 50.0))
    rows = []
    for name, limit, rate in flights:
        rows.append(one(args.out, name, args.flight_s, limit, rate))
        print(json.dumps(rows[-1]), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "serial_radio.json").write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
