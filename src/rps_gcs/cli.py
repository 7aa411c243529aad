"""rps-gcs: the ground station.

    rps-gcs --config configs/gcs.toml --connect udpin:127.0.0.1:14550 --out DIR
            [--viewer spawn|web|none] [--duration S] [--set section.key=value ...]
"""

from __future__ import annotations

from rps_gcs.realtime import single_threaded_blas

single_threaded_blas()  # before numpy is imported (docs/performance.md)

import argparse
import asyncio
import json
import sys
from pathlib import Path

from rps_gcs.config import ConfigError


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="rps-gcs", description="rps ground station: prediction, SPASM, quickened display")
    ap.add_argument("--config", default="configs/gcs.toml")
    ap.add_argument("--connect", default="udpin:127.0.0.1:14550", help="udpin:HOST:PORT or udpout:HOST:PORT")
    ap.add_argument("--out", required=True, help="output directory: run.rrd, gcs.tlog, summary.json")
    ap.add_argument("--viewer", choices=["spawn", "web", "none"], default=None)
    ap.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    ap.add_argument("--pilot", default=None, metavar="udpin:HOST:PORT",
                    help="where a joystick GCS sends MANUAL_CONTROL (with pilot.source = manual_control)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="SECTION.KEY=VALUE")
    a = ap.parse_args(argv)
    from rps_gcs.config.gcs import load_gcs_config
    from rps_gcs.connection import parse_connection

    try:
        cfg = load_gcs_config(a.config, a.sets)
        endpoint = parse_connection(a.connect)
        pilot = parse_connection(a.pilot) if a.pilot else None
        if pilot is not None and pilot.kind != "udpin":
            raise ValueError(f"--pilot {a.pilot!r}: only udpin:HOST:PORT is supported")
    except (ConfigError, ValueError) as exc:
        print(f"rps-gcs: {exc}", file=sys.stderr)
        return 2
    from rps_gcs.process import GcsProcess

    proc = GcsProcess(cfg, endpoint, Path(a.out), viewer=a.viewer, pilot_endpoint=pilot)
    summary = asyncio.run(proc.run(a.duration))
    keys = ("status", "iae_theta_rad_s", "final_abs_error_rad", "n_yc_peak_to_peak_last_5s_g", "lambda_hat_final",
            "measured_rtt_s", "measured_uplink_s", "measured_downlink_s")
    print("rps-gcs summary: " + json.dumps({k: summary.get(k) for k in keys}))
    print(f"outputs: {Path(a.out) / 'summary.json'}, {Path(a.out) / 'gcs.tlog'}, {Path(a.out) / 'run.rrd'} "
          f"(open with: rerun {Path(a.out) / 'run.rrd'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
