"""The asyncio shell around two :class:`NetemLink` directions: a transparent UDP relay.

Datagrams arriving on the listen socket come from the *client*; they go through the uplink
model to the forward address. The client's address (preset, or learned) changes only on a
datagram holding a valid MAVLink frame of the followed system (the first sysid heard on the
listen side), and only after the current address has been silent for ``CLIENT_HOLD_S``: one
junk byte, or a spoofed frame from another port while the client talks, used to redirect the
downlink. Every datagram is still relayed untouched. Datagrams arriving on the relay's own
forward-side socket go through the downlink model back to the client. (``listen_faces="vehicle"``
swaps which model each way uses, for setups where the autopilot is the side that sends first.)

Timing: the model's clock is the loop's clock (``time.monotonic``). Each direction keeps
one timer at its model's ``next_delivery_s()``. asyncio's default epoll selector rounds
every timeout *up* to a whole millisecond, so the default here is a loop on
``selectors.SelectSelector`` (float timeouts, ~0.1 ms median error measured; see
docs/link-performance.md). The loop never runs a timer early, and the relay only hands
packets to the kernel once the model says they are due, so no packet leaves early.
The scheduling error (time just before ``sendto`` minus the model's ``deliver_at``) of
every packet is kept in :class:`SchedulingErrors`.
"""

from __future__ import annotations

import asyncio
import json
import math
import signal
import socket
import sys
import time
from array import array
from dataclasses import dataclass
from typing import Any, Callable, TextIO

import numpy as np

from rps_gcs.metrics import lateness_ms
from rps_gcs.realtime import RealtimeMode, RealtimeRequest, enter_realtime, precise_event_loop

CLIENT_HOLD_S = 1.0

__all__ = ["UdpAddress", "parse_udp_address", "SchedulingErrors", "Relay", "run_relay", "new_event_loop"]


@dataclass(frozen=True)
class UdpAddress:
    host: str
    port: int

    def validate(self) -> None:
        if not 0 <= self.port <= 65535:
            raise ValueError(f"port: must lie in [0, 65535], got {self.port}")

    def __post_init__(self) -> None:
        self.validate()

    def __str__(self) -> str:
        return f"udp:{self.host}:{self.port}"

    @property
    def sockaddr(self) -> tuple[str, int]:
        return (self.host, self.port)


def parse_udp_address(text: str, option: str = "address", udp_means: str = "udpin",
                      allowed: tuple[str, ...] = ("udpin", "udpout")) -> UdpAddress:
    """``"udp:127.0.0.1:14550"`` (the prefix is optional; ``udpin:``/``udpout:`` are taken too, with
    the grammar of every rps tool, rps_gcs.connection) -> UdpAddress."""
    from rps_gcs.connection import parse_connection

    body = text.strip()
    if body.partition(":")[0] not in ("udp", "udpin", "udpout"):
        body = "udp:" + body
    ep = parse_connection(body, option, allowed, udp_means)
    return UdpAddress(ep.host, ep.port)


class SchedulingErrors:
    """Actual send time minus intended send time of each packet, in seconds."""

    def __init__(self, max_samples: int = 2_000_000):
        self._s = array("d")
        self.max_samples = max_samples
        self.count = 0
        self.max_s = -math.inf
        self.min_s = math.inf

    def add(self, err_s: float) -> None:
        self.count += 1
        if err_s > self.max_s:
            self.max_s = err_s
        if err_s < self.min_s:
            self.min_s = err_s
        if len(self._s) < self.max_samples:
            self._s.append(err_s)

    def as_array(self) -> np.ndarray:
        return np.frombuffer(self._s, dtype=np.float64).copy()

    def summary_ms(self) -> dict[str, float | int | None]:
        """The shape rps-emu and rps-gcs report their lateness in (count, min, max: every packet)."""
        return lateness_ms(self.as_array(), self.count, self.min_s, self.max_s)


def new_event_loop(selector: str = "select") -> asyncio.AbstractEventLoop:
    """An event loop with float-resolution timeouts (``"select"``) or asyncio's default."""
    if selector == "select":
        return precise_event_loop()
    if selector == "default":
        return asyncio.new_event_loop()
    raise ValueError(f"selector: must be 'select' or 'default', got {selector!r}")


class _Direction:
    def __init__(self, name: str, model: Any):
        self.name = name
        self.model = model
        self.errors = SchedulingErrors()
        self.timer: asyncio.TimerHandle | None = None
        self.timer_at = math.inf
        self.sock: socket.socket | None = None
        self.dest: tuple[str, int] | None = None
        self.received = 0
        self.forwarded = 0
        self.send_errors = 0

    def stats(self) -> dict[str, Any]:
        m = self.model
        counters = (m.counters() if hasattr(m, "counters")
                    else {"sent": m.sent, "delivered": m.delivered, "queued": len(m)})
        spec = getattr(m, "spec", None)
        return {
            "spec": spec.to_tc() if spec is not None else f"delay {getattr(m, 'delay_s', 0.0)!r}s",
            "received": self.received,
            "forwarded": self.forwarded,
            "send_errors": self.send_errors,
            **counters,
            "sched_error_ms": self.errors.summary_ms(),
        }


class Relay:
    """Two sockets and two link models on one event loop. Build it, then ``await start()``."""

    def __init__(
        self,
        listen: UdpAddress,
        forward: UdpAddress,
        uplink: Any,
        downlink: Any,
        client: UdpAddress | None = None,
        forward_bind: UdpAddress | None = None,
        listen_faces: str = "gcs",
        clock: Callable[[], float] = time.monotonic,
    ):
        if listen_faces not in ("gcs", "vehicle"):
            raise ValueError(f"listen_faces: must be 'gcs' or 'vehicle', got {listen_faces!r}")
        self.listen = listen
        self.forward = forward
        self.forward_bind = forward_bind or UdpAddress(
            "127.0.0.1" if forward.host in ("127.0.0.1", "localhost") else "0.0.0.0", 0)
        self.clock = clock
        self.uplink = _Direction("uplink", uplink)
        self.downlink = _Direction("downlink", downlink)
        # toward the forward address / back toward the listen-side client
        self._to_forward, self._to_client = (
            (self.uplink, self.downlink) if listen_faces == "gcs" else (self.downlink, self.uplink)
        )
        self._to_forward.dest = forward.sockaddr
        self._to_client.dest = client.sockaddr if client else None
        self.no_client = 0
        self.client_changes_refused = 0  # datagrams from another address that did not move the client
        self.client_sysid: int | None = None
        self._client_heard_s = -math.inf
        # the frame parser of _from_followed, made now: importing pymavlink's dialect (slow, slower
        # on a loaded machine) on the first client datagram held that datagram and the ones behind it
        from pymavlink.dialects.v20 import common as mavlink

        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self.listen_sock: socket.socket | None = None
        self.forward_sock: socket.socket | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    # -- setup ------------------------------------------------------------------------------
    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        self._loop = loop
        self.listen_sock = _udp_socket(self.listen)
        self.forward_sock = _udp_socket(self.forward_bind)
        self._to_forward.sock = self.forward_sock
        self._to_client.sock = self.listen_sock
        loop.add_reader(self.listen_sock.fileno(), self._drain, self.listen_sock, True)
        loop.add_reader(self.forward_sock.fileno(), self._drain, self.forward_sock, False)

    def close(self) -> None:
        for d in (self.uplink, self.downlink):
            if d.timer is not None:
                d.timer.cancel()
                d.timer = None
        for sock in (self.listen_sock, self.forward_sock):
            if sock is not None:
                if self._loop is not None:
                    self._loop.remove_reader(sock.fileno())
                sock.close()
        self.listen_sock = self.forward_sock = None

    @property
    def listen_address(self) -> UdpAddress:
        return UdpAddress(*self.listen_sock.getsockname()[:2])

    @property
    def forward_local_address(self) -> UdpAddress:
        return UdpAddress(*self.forward_sock.getsockname()[:2])

    # -- datapath ---------------------------------------------------------------------------
    def _drain(self, sock: socket.socket, from_listen: bool) -> None:
        # Read what is queued (bounded) so a burst costs one wake-up, then reschedule once.
        d = None
        for _ in range(64):
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ICMP port unreachable reported on the socket
                continue
            now = self.clock()
            if from_listen:
                self._learn_client(now, addr[:2], data)
                d = self._to_forward
            else:
                if self._to_client.dest is None:
                    self.no_client += 1
                    continue
                d = self._to_client
            d.received += 1
            d.model.send(now, data)
        if d is not None:
            self._reschedule(d)

    def _learn_client(self, now: float, addr: tuple, data: bytes) -> None:
        dest = self._to_client.dest
        if addr == dest:
            self._client_heard_s = now
            return
        if (dest is None or now - self._client_heard_s > CLIENT_HOLD_S) and self._from_followed(data):
            self._to_client.dest, self._client_heard_s = addr, now
        else:
            self.client_changes_refused += 1

    def _from_followed(self, data: bytes) -> bool:
        """Whether ``data`` holds a valid MAVLink frame of the followed system (the first
        system heard becomes the followed one)."""
        p = self._parser
        try:
            msgs = p.parse_buffer(bytes(data)) or []
        except Exception:  # a peer's bytes never stop the relay
            msgs = []
        p.buf, p.buf_index = bytearray(), 0  # a datagram stands alone
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                continue
            if self.client_sysid is None:
                self.client_sysid = m.get_srcSystem()
            if m.get_srcSystem() == self.client_sysid:
                return True
        return False

    def _reschedule(self, d: _Direction) -> None:
        t = d.model.next_delivery_s()
        if t is None:
            return
        if d.timer is not None:
            if d.timer_at <= t:
                return
            d.timer.cancel()
        d.timer_at = t
        d.timer = self._loop.call_at(t, self._fire, d)

    def _fire(self, d: _Direction) -> None:
        d.timer = None
        d.timer_at = math.inf
        due = d.model.poll(self.clock())
        sock, dest = d.sock, d.dest
        for at, pkt in due:
            t_send = self.clock()
            try:
                sock.sendto(pkt, dest)
                d.forwarded += 1
            except (BlockingIOError, InterruptedError, OSError):
                d.send_errors += 1
            d.errors.add(t_send - at)
        self._reschedule(d)

    def stats(self) -> dict[str, Any]:
        return {"uplink": self.uplink.stats(), "downlink": self.downlink.stats(), "no_client": self.no_client,
                "client_changes_refused": self.client_changes_refused}


def _udp_socket(addr: UdpAddress) -> socket.socket:
    try:  # the error names the address (which of the relay's two sockets failed)
        infos = socket.getaddrinfo(addr.host, addr.port, type=socket.SOCK_DGRAM)
    except OSError as exc:
        raise OSError(exc.errno, f"{addr}: host {addr.host!r}: {exc.strerror}") from None
    family, _, _, _, sockaddr = infos[0]
    sock = socket.socket(family, socket.SOCK_DGRAM)
    for opt in (socket.SO_RCVBUF, socket.SO_SNDBUF):
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, 4 << 20)
        except OSError:
            pass
    try:
        sock.bind(sockaddr)
    except OSError as exc:
        sock.close()
        raise OSError(exc.errno, f"{addr}: cannot bind: {exc.strerror}") from None
    sock.setblocking(False)
    return sock


def _stats_line(relay: Relay) -> str:
    parts = []
    for d in (relay.uplink, relay.downlink):
        s = d.stats()
        e = s["sched_error_ms"]
        late = f"late p50 {e['p50']} p99 {e['p99']} max {e['max']} ms" if e["n"] else "late -"
        parts.append(
            f"{d.name}: in {s['received']} out {s['forwarded']} lost {s.get('lost', 0)} dup {s.get('duplicated', 0)} "
            f"reord {s.get('reordered', 0)} corrupt {s.get('corrupted', 0)} limit {s.get('dropped_limit', 0)} "
            f"queued {s['queued']} {late}"
        )
    return "rps-netem: " + " | ".join(parts)


async def _serve(relay: Relay, stats_interval_s: float, duration_s: float | None, ready: Callable[[Relay], None],
                 err: TextIO, realtime: RealtimeRequest | None = None) -> RealtimeMode:
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(sig, stop.set)
        except (NotImplementedError, RuntimeError, ValueError):  # not the main thread
            pass
    await relay.start()
    mode = enter_realtime(realtime, lambda line: print(f"rps-netem: {line}", file=err, flush=True))
    if realtime is not None:
        print(f"rps-netem: {mode.line()}", file=err, flush=True)
    ready(relay)

    async def report() -> None:
        while True:
            await asyncio.sleep(stats_interval_s)
            print(_stats_line(relay), file=err, flush=True)

    reporter = asyncio.ensure_future(report()) if stats_interval_s and stats_interval_s > 0 else None
    try:
        if duration_s is not None:
            try:
                await asyncio.wait_for(stop.wait(), timeout=duration_s)
            except asyncio.TimeoutError:
                pass
        else:
            await stop.wait()
    finally:
        if reporter is not None:
            reporter.cancel()
        relay.close()
    return mode


def run_relay(
    relay: Relay,
    stats_interval_s: float = 5.0,
    duration_s: float | None = None,
    selector: str = "select",
    out: TextIO = sys.stdout,
    err: TextIO = sys.stderr,
    realtime: RealtimeRequest | None = None,
) -> dict[str, Any]:
    """Run until SIGINT/SIGTERM (or ``duration_s``), in the real-time mode if ``realtime``.
    Prints one JSON ``ready`` line and one JSON ``stats`` line to ``out``; returns the final
    stats (with what the real-time mode was at the end)."""

    def ready(r: Relay) -> None:
        print(json.dumps({"event": "ready", "listen": str(r.listen_address),
                          "forward_local": str(r.forward_local_address), "forward": str(r.forward)}),
              file=out, flush=True)
        print(f"rps-netem: listening on {r.listen_address}, forwarding to {r.forward} "
              f"from {r.forward_local_address}", file=err, flush=True)

    loop = new_event_loop(selector)
    try:
        mode = loop.run_until_complete(_serve(relay, stats_interval_s, duration_s, ready, err, realtime))
    finally:
        loop.close()
    stats = {**relay.stats(), "realtime": mode.as_dict()}
    print(_stats_line(relay), file=err, flush=True)
    if realtime is not None:
        print(f"rps-netem: at exit: {mode.line()}", file=err, flush=True)
    print(json.dumps({"event": "stats", **stats}), file=out, flush=True)
    return stats
