"""``rps-netem``: a netem-style UDP relay between a ground station and a vehicle.

    rps-netem --listen udp:127.0.0.1:14551 --forward udp:127.0.0.1:14550 \\
              --uplink "delay 300ms 50ms loss 1%" --downlink "delay 300ms 50ms" --seed 7

Addresses: udp:HOST:PORT, udpin: (--listen, --forward-bind) or udpout: (--forward, --client), the
grammar of every rps tool (rps_gcs.connection). Exit codes: 0 clean stop (SIGINT/SIGTERM/--duration),
2 bad arguments, a bad spec or an address that cannot be used (the message names it).
"""

from __future__ import annotations

from rps_gcs.realtime import add_realtime_arguments, realtime_request, single_threaded_blas

single_threaded_blas()  # before numpy is imported (docs/performance.md)

import argparse
import sys

from .factory import build_link
from .relay import Relay, parse_udp_address, run_relay


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="rps-netem",
        description="Transparent UDP relay with a netem-style impairment model per direction.",
        epilog='Spec example: "delay 250ms 20ms 25% distribution normal loss 1% duplicate 0.5% '
        'reorder 10% 50% gap 5 corrupt 0.1% rate 1mbit 20 limit 1000" (units required). See docs/netem.md.',
    )
    p.add_argument("--listen", required=True,
                   help="udp:HOST:PORT (or udpin:) to bind; the client (ground station) sends here")
    p.add_argument("--forward", required=True,
                   help="udp:HOST:PORT (or udpout:) to forward uplink datagrams to (the vehicle)")
    p.add_argument("--uplink", default="",
                   help="tc-netem style spec for client -> forward (default empty: no impairment)")
    p.add_argument("--downlink", default="",
                   help="tc-netem style spec for forward -> client (default empty: no impairment)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random stream (default 0)")
    p.add_argument("--stats-interval", type=float, default=5.0, metavar="S",
                   help="print stats to stderr every S seconds (0: only at exit; default %(default)s)")
    p.add_argument("--client", default=None, help="udp:HOST:PORT of the client, if it must receive before it sends")
    p.add_argument("--forward-bind", default=None,
                   help="udp:HOST:PORT for the relay's forward-side socket (default: ephemeral)")
    p.add_argument("--listen-faces", choices=("gcs", "vehicle"), default="gcs",
                   help="which side sends to --listen (default gcs); 'vehicle' swaps which spec applies each way")
    p.add_argument("--selector", choices=("select", "default"), default="select",
                   help="event loop selector: 'select' (default) has sub-ms timeouts; asyncio's default rounds "
                        "up to 1 ms")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds")
    add_realtime_arguments(p)
    return p


def _addresses(args):
    """(listen, forward, client, forward_bind) in the grammar of every rps tool: ``udp:`` binds
    for the sockets the relay owns and sends for the peers it names (as MAVProxy's --master/--out)."""
    bind, send = dict(udp_means="udpin", allowed=("udpin",)), dict(udp_means="udpout", allowed=("udpout",))
    return (parse_udp_address(args.listen, "--listen", **bind), parse_udp_address(args.forward, "--forward", **send),
            parse_udp_address(args.client, "--client", **send) if args.client else None,
            parse_udp_address(args.forward_bind, "--forward-bind", **bind) if args.forward_bind else None)


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        listen, forward, client, forward_bind = _addresses(args)
    except ValueError as exc:
        print(f"rps-netem: error: {exc}", file=sys.stderr)
        return 2
    if args.seed < 0:
        parser.error("--seed: must be >= 0")
    if args.duration is not None and not args.duration > 0:
        parser.error(f"--duration {args.duration:g}: must be > 0")
    links = {}
    for name in ("uplink", "downlink"):
        text = getattr(args, name)
        try:
            links[name] = build_link(text if text.strip() else None, args.seed, name)
        except ValueError as exc:
            print(f"rps-netem: error: --{name}: {exc}", file=sys.stderr)
            return 2
    try:
        relay = Relay(listen, forward, links["uplink"], links["downlink"], client=client,
                      forward_bind=forward_bind, listen_faces=args.listen_faces)
        run_relay(relay, stats_interval_s=args.stats_interval, duration_s=args.duration, selector=args.selector,
                  realtime=realtime_request(args))
    except OSError as exc:  # the message names the address (relay._udp_socket)
        print(f"rps-netem: error: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
