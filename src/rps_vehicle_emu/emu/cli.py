"""``rps-emu``: the vehicle emulator process (docs/protocol.md).

    rps-emu [--config FILE] [--gcs udpout:127.0.0.1:14550 [--gcs udpout:HOST:PORT ...] | --gcs /dev/ttyX:BAUD] \
            [--uplink "delay 250ms 20ms loss 1%"] [--downlink "..."] [--seed N] [--duration S]
            [--personality rps|ardupilot] [--signing-key-file PATH] [--json] [--realtime [PRIORITY]]

Without --config the packaged emu.toml is used (from any directory). --gcs takes the connection
grammar of every rps tool (rps_gcs.connection; udp: = udpout here, the station it names).
Exit codes: 0 after SIGINT/SIGTERM or --duration, 2 on a configuration, usage or start-up error.
"""

from __future__ import annotations

from rps_gcs.realtime import add_realtime_arguments, realtime_request, run_loop, single_threaded_blas

single_threaded_blas()  # before numpy is imported (docs/performance.md)

import argparse
import sys
import time
from pathlib import Path

from rps_gcs.config_base import ConfigError, blame, override_help
from rps_gcs.preflight import seed as seed_arg


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rps-emu", description="The rps vehicle as a MAVLink autopilot.")
    p.add_argument("--config", default=None, help="emulator config file (default: the packaged emu.toml)")
    p.add_argument("--gcs", action="append", default=None,
                   help="udpout:HOST:PORT or udp:HOST:PORT (send there), udpin:HOST:PORT (bind, reply to the "
                        "station's address), tcpin:HOST:PORT (listen) or /dev/ttyX:BAUD (a serial device, pyserial; "
                        "docs/serial.md) (default udpout:127.0.0.1:14550). "
                        "Repeatable: more udpout: stations get the same telemetry (QGroundControl beside rps-gcs)")
    p.add_argument("--json", action="store_true", help="print the ready/stats/exit records as JSON lines")
    p.add_argument("--uplink", metavar="SPEC",
                   help="uplink impairment, tc-netem syntax, e.g. 'delay 250ms 20ms loss 1%%' (docs/netem.md; "
                        "default: the config's link.uplink)")
    p.add_argument("--downlink", metavar="SPEC",
                   help="downlink impairment, tc-netem syntax (default: the config's link.downlink)")
    p.add_argument("--seed", type=seed_arg, metavar="N",
                   help="the seed of the uncertainty draws and the link models, >= 0 (default: the config's seed)")
    p.add_argument("--duration", type=float, metavar="S", help="stop after this many seconds (default: run until "
                   "SIGINT/SIGTERM)")
    p.add_argument("--personality", choices=["rps", "ardupilot"],
                   help="the autopilot to look like (overrides the config's personality)")
    p.add_argument("--signing-key-file", metavar="PATH",
                   help="MAVLink 2 signing: 32 raw key bytes, or a passphrase line (key = sha256, as MAVProxy)")
    p.add_argument("--signing-state", metavar="PATH",
                   help="where the signing replay table is kept across restarts "
                        "(default with a key: KEYFILE.streams.json; 'none': not kept)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help=override_help("failsafe.timeout_s=2 --set personality=ardupilot")
                   + "; docs/configuration.md lists the keys")
    add_realtime_arguments(p)
    return p


def _build_link(spec, seed: int, direction: str, source: str):
    """The link model of one direction; a bad spec is told against ``source``: the --uplink or
    --downlink flag, the --set that gave it, or the config file."""
    from rps_vehicle_emu.link.factory import build_link

    try:
        return build_link(dict(spec) if hasattr(spec, "keys") else spec, seed, direction)
    except ValueError as exc:
        raise ConfigError(source, f"link.{direction}", str(exc)) from None


def _link_source(args, direction: str, sets: list[str], cfg_path: str) -> str:
    flag = getattr(args, direction)
    return f"--{direction} {flag}" if flag is not None else str(blame(f"link.{direction}", cfg_path, sets))


def _links(cfg, args, sets: list[str]):
    """(make_uplink, the downlink model); a bad spec of either direction raises before the run."""
    seed = cfg.file.seed
    downlink = _build_link(cfg.link.downlink, seed, "downlink", _link_source(args, "downlink", sets, cfg.path))
    up_source = _link_source(args, "uplink", sets, cfg.path)
    _build_link(cfg.link.uplink, seed, "uplink", up_source)

    def make_uplink(channel: str):
        # one model per input channel; every channel of a run draws the same stream
        return _build_link(cfg.link.uplink, seed, "uplink", up_source)
    return make_uplink, downlink


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from rps_vehicle_emu.emu.config import load_emu_config
    from rps_vehicle_emu.emu.personalities import make_emulated_vehicle
    from rps_gcs.config.packaged import VEHICLE_PACKAGE, resolve_config
    from rps_gcs.preflight import positive_seconds
    from rps_vehicle_emu.emu.console import human_line
    from rps_vehicle_emu.emu.process import EmuProcess, parse_endpoint

    try:
        endpoint, *also_to = [parse_endpoint(text) for text in args.gcs or ["udpout:127.0.0.1:14550"]]
        positive_seconds(args.duration)
    except ValueError as exc:
        print(f"rps-emu: {exc}", file=sys.stderr)
        return 2
    from rps_gcs.mavlink.signing import SigningKeyError, load_key

    sets = list(args.set) + ([f"personality={args.personality}"] if args.personality else [])
    try:
        config = resolve_config(args.config, VEHICLE_PACKAGE, "emu.toml", "rps-emu")
        cfg = load_emu_config(config, sets, seed=args.seed, uplink=args.uplink, downlink=args.downlink)
        key_file = args.signing_key_file or cfg.file.signing.key_file
        key = load_key(key_file) if key_file else None
        make_uplink, downlink = _links(cfg, args, sets)
        core = make_emulated_vehicle(cfg.file, cfg.airframe, boot_unix_s=time.time(), signing_key=key)
    except ConfigError as exc:
        print(f"rps-emu: config error: {exc.file}: {exc.key}: {exc.reason}", file=sys.stderr)
        return 2
    except SigningKeyError as exc:
        print(f"rps-emu: --signing-key-file: {exc}", file=sys.stderr)
        return 2
    rt = realtime_request(args)
    state = args.signing_state or (f"{key_file}.streams.json" if key else None)
    if state not in (None, "none") and Path(state).is_symlink():  # saved through write_atomic; said at start
        print(f"rps-emu: --signing-state: {state}: is a symbolic link; refusing to write through it", file=sys.stderr)
        return 2

    def log(record: str) -> None:
        print(record if args.json else human_line(record), file=sys.stderr, flush=True)

    try:
        shell = EmuProcess(core, endpoint, make_uplink, downlink, duration_s=args.duration,
                           stats_interval_s=cfg.file.stats.interval_s, log=log,
                           signing_state=None if state in (None, "none") else state, realtime=rt,
                           also_to=tuple(also_to), plant=f"{cfg.file.vehicle.describe()}, config {config}")
        return run_loop(shell.run(), rt)
    except ValueError as exc:  # a second --gcs that is not udpout
        print(f"rps-emu: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. the port is taken
        print(f"rps-emu: --gcs {endpoint}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
