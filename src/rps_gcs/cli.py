"""rps-gcs: the ground station.

    rps-gcs [--config FILE] [--connect udpin:127.0.0.1:14550] --out DIR
            [--adapter auto|rps|ardupilot|px4] [--engage] [--signing-key-file PATH]
            [--viewer spawn|web|none] [--display pilot|hud|engineer|both] [--duration S]
            [--web-port PORT] [--grpc-port PORT]
            [--set section.key=value ...] [--realtime [PRIORITY]] [--realtime-policy fifo|rr]
    rps-gcs [--config FILE] [--set ...] --print-config

--connect: the connection grammar of every rps tool (rps_gcs.connection): udpin:HOST:PORT,
udp:HOST:PORT (= udpin here), udpout:HOST:PORT, tcp:HOST:PORT (connect), tcpin:HOST:PORT (listen),
/dev/ttyX:BAUD (serial). Without --config the packaged gcs.toml is used (from any directory).
Exit codes: 0; 1 when no vehicle was ever heard; 2 on a configuration, usage or start-up error
(the message names the option, address, path or device).
"""

from __future__ import annotations

from rps_gcs.realtime import add_realtime_arguments, realtime_request, run_loop, single_threaded_blas

single_threaded_blas()  # before numpy is imported (docs/performance.md)

import argparse
import json
import math
import sys
from pathlib import Path

from rps_gcs.config import ConfigError, override_help
from rps_gcs.preflight import check_out_dir, tcp_port  # rps-gcs checks --out before it flies

CONNECT_HELP = ("where the vehicle is: udpin:HOST:PORT (listen; udp: is the same here), udpout:HOST:PORT, "
                "tcp:HOST:PORT, tcpin:HOST:PORT or /dev/ttyX:BAUD (default %(default)s: loopback, so nothing "
                "off this machine can command the vehicle unasked; udpin:0.0.0.0:14550 listens on every "
                "interface, as QGroundControl and MAVProxy do)")


def flag_sets(a: argparse.Namespace) -> list[str]:
    """The --set overrides, then the ones the convenience flags stand for (--adapter, --engage,
    --display, --web-port, --grpc-port)."""
    sets = list(a.sets)
    if a.adapter:
        sets.append(f"adapter.kind={a.adapter}")
    if a.engage:
        sets.append("adapter.engage=true")
    if a.display:
        sets.append(f"display.layout={a.display}")
    if a.web_port is not None:
        sets.append(f"display.web_port={a.web_port}")
    if a.grpc_port is not None:
        sets.append(f"display.grpc_port={a.grpc_port}")
    return sets


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="rps-gcs", description="rps ground station: prediction, SPASM, quickened display")
    ap.add_argument("--config", default=None, help="station config (default: the packaged gcs.toml)")
    ap.add_argument("--connect", default="udpin:127.0.0.1:14550", help=CONNECT_HELP)
    ap.add_argument("--adapter", choices=["auto", "rps", "ardupilot", "px4"], default=None,
                    help="autopilot protocol (default: adapter.kind, 'auto' = from HEARTBEAT.autopilot)")
    ap.add_argument("--engage", action="store_true",
                    help="take control: request GUIDED (ArduPlane) / OFFBOARD (PX4), hand back on exit")
    ap.add_argument("--signing-key-file", default=None, metavar="PATH",
                    help="MAVLink 2 signing: 32 raw key bytes, or a passphrase line (key = sha256, as MAVProxy)")
    ap.add_argument("--out", help="output directory: run.rrd, gcs.tlog, summary.json (required to fly)")
    ap.add_argument("--viewer", choices=["spawn", "web", "none"], default=None,
                    help="live display: spawn (native viewer), web (a browser on this machine; the URL is "
                         "printed), none (default: display.viewer)")
    ap.add_argument("--display", choices=["pilot", "hud", "engineer", "both"], default=None,
                    help="the layout: the HUD and 3D view, the HUD alone (lightest for a browser without a GPU), "
                         "the engineering panels, or both (default: display.layout)")
    ap.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    ap.add_argument("--pilot", default=None, metavar="udpin:HOST:PORT",
                    help="where a joystick GCS sends MANUAL_CONTROL (with pilot.source = manual_control)")
    ap.add_argument("--web-port", "--web-viewer-port", dest="web_port", type=tcp_port, default=None, metavar="PORT",
                    help="--viewer web: the page's HTTP port, rerun's --web-viewer-port (default: display.web_port, "
                         "9090)")
    ap.add_argument("--grpc-port", type=tcp_port, default=None, metavar="PORT",
                    help="the live viewer's gRPC port, rerun's --port and the SDK's grpc_port: --viewer web serves "
                         "it, --viewer spawn starts (or reuses) a native viewer there (default: display.grpc_port, "
                         "9876)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help=override_help("link.uplink_delay_s=0.5 --set controller.kind=lqr")
                    + "; --print-config shows every key, docs/configuration.md what each means")
    ap.add_argument("--print-config", action="store_true", help="write the effective config as TOML and exit")
    add_realtime_arguments(ap)
    return ap


def _print_config(cfg, path: Path) -> None:
    from rps_gcs.config.dump import to_toml

    header = f"rps-gcs effective config: {path}, --set applied"
    if cfg.airframe.profile:  # its derived values are written out; reading them back must not derive again
        header += f"\nthe model and gains below come from the airframe profile {cfg.airframe.profile}"
        cfg = cfg.model_copy(update={"airframe": cfg.airframe.model_copy(update={"profile": ""})})
    sys.stdout.write(to_toml(cfg, header))


def _setup(a):
    """Config, key and endpoints from the arguments; raises ConfigError/SigningKeyError/ValueError."""
    from rps_gcs.config.gcs import load_gcs_config
    from rps_gcs.config.packaged import STATION_PACKAGE, resolve_config
    from rps_gcs.connection import parse_connection
    from rps_gcs.mavlink.signing import load_key
    from rps_gcs.preflight import check_viewer, positive_seconds

    sets = flag_sets(a)
    path = resolve_config(a.config, STATION_PACKAGE, "gcs.toml", "rps-gcs")
    cfg = load_gcs_config(path, sets)
    if a.print_config:
        return path, cfg, None, None, None
    if a.out is None:
        raise ValueError("--out: required (the directory for run.rrd, gcs.tlog and summary.json)")
    key_file = a.signing_key_file or cfg.signing.key_file
    key = load_key(key_file) if key_file else None
    endpoint = parse_connection(a.connect, "--connect")
    pilot = parse_connection(a.pilot, "--pilot", ("udpin",)) if a.pilot else None
    positive_seconds(a.duration)
    check_viewer(a.viewer or cfg.display.viewer, cfg.display.web_port, cfg.display.grpc_port)
    return path, cfg, key, endpoint, pilot


def _sig4(v):
    return float(f"{v:.4g}") if isinstance(v, float) and math.isfinite(v) else v


def _report(summary: dict, out: Path, proc) -> int:
    from rps_gcs.preflight import rerun_executable

    keys = ("status", "iae_theta_rad_s", "final_abs_error_rad", "n_yc_peak_to_peak_last_5s_g", "lambda_hat_final",
            "measured_rtt_s", "measured_uplink_s", "measured_downlink_s")
    # four significant digits on the console (summary.json keeps every digit)
    print("rps-gcs summary: " + json.dumps({k: _sig4(summary.get(k)) for k in keys}))
    late = summary["timing"]["tick_late_ms"]
    print(f"rps-gcs timing: control tick late p50 {late['p50']} p99 {late['p99']} max {late['max']} ms, "
          f"{proc.realtime.line()}")
    times = summary["health"]["time_in_status_s"]
    print("rps-gcs time in status: " + ", ".join(f"{k} {v:.1f} s" for k, v in times.items() if v >= 0.05)
          + f"; the flight's status {summary['status']} (profile {summary['status_profile']}, "
          f"worst 5 s window after it: {(summary['flight_windows']['worst'] or {}).get('status')})")
    heard = proc.ep.target_system is not None
    print(f"outputs: {out / 'summary.json'}, {out / 'gcs.tlog'}, {out / 'run.rrd'} "
          f"(open with: {rerun_executable() or 'rerun'} {out / 'run.rrd'})")
    if not heard:
        print("rps-gcs: no vehicle was ever heard (exit 1)", file=sys.stderr)
    return 0 if heard else 1


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    from rps_gcs.mavlink.signing import SigningKeyError

    try:
        path, cfg, key, endpoint, pilot = _setup(a)
        if a.print_config:
            _print_config(cfg, path)
            return 0
        out = check_out_dir(a.out)
    except (ConfigError, SigningKeyError, ValueError) as exc:
        print(f"rps-gcs: {exc}", file=sys.stderr)
        return 2
    from rps_gcs.display.footer import quiet_footer_warning

    quiet_footer_warning()  # before rerun is imported; the footer is written when the run ends
    from rps_gcs.process import GcsProcess
    from rps_gcs.shell.transport import OpenError

    try:
        rt = realtime_request(a)
        proc = GcsProcess(cfg, endpoint, out, viewer=a.viewer, pilot_endpoint=pilot, signing_key=key)
        summary = run_loop(proc.run(a.duration, realtime=rt), rt)
    except OSError as exc:  # the outputs cannot be opened (a race with the check above, a full disk)
        print(f"rps-gcs: --out {a.out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except OpenError as exc:  # the port is taken, the device is missing
        print(f"rps-gcs: {exc}", file=sys.stderr)
        return 2
    return _report(summary, out, proc)


if __name__ == "__main__":
    sys.exit(main())
