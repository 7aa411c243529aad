"""The rps-emu process: a thin asyncio shell around ``MavlinkVehicle`` and two link models.

    socket --recv--> uplink.send(t) ... uplink.poll(now) --> core.receive(now, bytes)
    core.poll(now) --> downlink.send(now) ... downlink.poll(now) --> socket send

The plant is ticked on absolute deadlines ``t_boot + k * dt`` from ``time.monotonic()``; a
late wake-up steps the integer plant clock to catch up (the core integrates every missed
step) and counts an overrun, so vehicle time never drifts from the wall clock.
"""

from __future__ import annotations

import asyncio
import ipaddress
import json
import math
import signal
import socket
import sys
import time
import traceback
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from rps_gcs.realtime import RealtimeRequest, enter_realtime
from rps_vehicle_emu.emu.mavlink_vehicle import MavlinkVehicle
from rps_vehicle_emu.emu.serial_port import SERIAL, SerialPort
from rps_vehicle_emu.emu.signing_state import SigningStateFile
from rps_vehicle_emu.emu.tick_stats import TickStats
from rps_vehicle_emu.emu.uplinks import UplinkQueues

# udpin: a new reply address is taken only when the current peer has sent no valid frame of our
# station for this long (on an unsigned link a spoofed frame from another port is a valid frame;
# the real station's traffic keeps the address, and a restarted station is adopted after this)
PEER_HOLD_S = 1.0
UDP_RCVBUF_BYTES = 4 << 20  # the kernel caps it at net.core.rmem_max
UDP, UDP_OTHERS = "udp", "udp-others"  # the uplink channels of a UDP endpoint: the station's, everyone else's
# a datagram from an address other than the station's longer than this is dropped unread: seven
# MAVLink 2 frames of the largest size (280 B); a station restarted on a new port sends one a datagram
OTHERS_MAX_DATAGRAM_BYTES = 2048
SIGNING_SAVE_S = 1.0  # how often the signing replay table is saved (a crash loses at most this)
TCP_WRITE_BUFFER_LIMIT = 1 << 20  # a TCP client that stops reading is disconnected


@dataclass(frozen=True)
class Endpoint:
    """A pymavlink/MAVProxy-style connection string."""

    kind: str  # "udpout" | "udpin" | "tcpin" | "serial"
    host: str  # serial: the device
    port: int  # serial: the baud rate

    def validate(self) -> None:
        if self.kind == "serial":
            return
        if self.kind not in ("udpout", "udpin", "tcpin"):
            raise ValueError(f"kind: must be udpout, udpin, tcpin or serial, got {self.kind!r}")
        if not 0 <= self.port <= 65535 or (self.kind == "udpout" and self.port == 0):
            raise ValueError(f"port: invalid port {self.port}")

    def __str__(self) -> str:
        return f"{self.host}:{self.port}" if self.kind == "serial" else f"{self.kind}:{self.host}:{self.port}"


def parse_endpoint(text: str, option: str = "--gcs") -> Endpoint:
    """``udpout:127.0.0.1:14550``, ``udp:`` (= udpout: the emulator names its station),
    ``udpin:0.0.0.0:14560``, ``tcpin:127.0.0.1:5760``, ``/dev/ttyUSB0:57600`` (the grammar of
    rps_gcs.connection)."""
    from rps_gcs.connection import parse_connection

    ep = parse_connection(text, option, ("udpout", "udpin", "tcpin", "serial"), udp_means="udpout")
    return Endpoint(ep.kind, ep.host, ep.port)


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


class _Udp(asyncio.DatagramProtocol):
    def __init__(self, shell: "EmuProcess"):
        self.shell = shell

    def datagram_received(self, data: bytes, addr) -> None:
        self.shell._on_datagram(data, addr)

    def error_received(self, exc: Exception) -> None:
        self.shell.io["tx_errors"] += 1


class EmuProcess:
    """Run ``core`` in real time behind ``endpoint``. ``make_uplink(name)`` builds one uplink
    model per input channel ("udp", or one per TCP client); ``downlink`` is shared."""

    def __init__(self, core: MavlinkVehicle, endpoint: Endpoint, make_uplink: Callable[[str], Any],
                 downlink: Any, duration_s: float | None = None, stats_interval_s: float = 5.0,
                 log: Callable[[str], None] | None = None, clock: Callable[[], float] = time.monotonic,
                 signing_state: str | Path | None = None, realtime: RealtimeRequest | None = None,
                 also_to: tuple[Endpoint, ...] = (), plant: str = ""):
        """``also_to``: more udpout stations (rps-emu --gcs repeated) sent every downlink frame from
        the same UDP socket; what they send back reaches the core as the main station's does.
        ``plant``: what the core flies, in words (the ready line says it)."""
        if also_to and (endpoint.kind in ("tcpin", "serial") or any(e.kind != "udpout" for e in also_to)):
            raise ValueError("--gcs: a second station must be udpout:HOST:PORT, beside a udp first one")
        self.also_to, self.plant = tuple((e.host, e.port) for e in also_to), plant
        self.core = core
        self.realtime_request = realtime
        self.realtime = None  # the RealtimeMode, once the run has started
        self.endpoint = endpoint
        self.make_uplink = make_uplink
        self.downlink = downlink
        self.duration_s = duration_s
        self.stats_interval_s = stats_interval_s
        self.log = log or (lambda line: print(line, file=sys.stderr, flush=True))
        self.signing_file = SigningStateFile(signing_state, core, self.log)
        self.clock = clock
        self.io = {"rx_datagrams": 0, "rx_dropped_queue": 0, "rx_oversized": 0, "rx_deferred_ticks": 0,
                   "tx_datagrams": 0, "tx_no_peer": 0, "tx_errors": 0, "internal_errors": 0, "tcp_clients": 0}
        self.tick_stats = TickStats()
        self.uplinks = UplinkQueues(make_uplink, clock, self.io)
        self._udp: asyncio.DatagramTransport | None = None
        self._udp_peer: tuple | None = None
        self._udp_peer_heard_s = -math.inf
        # per UDP channel, id(datagram) -> (datagram, sender): by identity, not content, so a copy
        # of the station's frame replayed from another port is not taken for the station's
        self._addr_of: dict[str, OrderedDict[int, tuple[bytes, tuple]]] = {UDP: OrderedDict(),
                                                                           UDP_OTHERS: OrderedDict()}
        self._tcp_writers: dict[str, asyncio.StreamWriter] = {}
        self._serial: SerialPort | None = None
        self._stop: asyncio.Event | None = None
        self._t_boot = 0.0
        self.bound_port: int | None = None

    # ---------------------------------------------------------------- I/O edges

    def _now(self) -> float:
        return self.clock() - self._t_boot

    def _on_datagram(self, data: bytes, addr) -> None:
        """A datagram into its uplink queue: the station's (where its valid frames came from, or
        anyone's before one did) or everyone else's, each with its own budgets and served every
        tick, so a flood from elsewhere cannot crowd the station's commands out (issue 28, item 9)."""
        self.io["rx_datagrams"] += 1
        data = bytes(data)
        channel = UDP if self._udp_peer is None or addr == self._udp_peer else UDP_OTHERS
        if channel == UDP_OTHERS and len(data) > OTHERS_MAX_DATAGRAM_BYTES:
            self.io["rx_oversized"] += 1  # unread: parsing big junk starved the plant loop (docs/reliability.md)
            return
        # who sent these bytes; the station's address changes only when, after the uplink delay,
        # the core finds a valid frame from our station in them (not any sender)
        sent_by = self._addr_of[channel]
        sent_by[id(data)] = (data, addr)
        if len(sent_by) > 256:  # entries of lost packets (delivered ones are popped)
            sent_by.popitem(last=False)
        self.uplinks.offer(self._now(), channel, data)

    async def _serve_tcp_client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.io["tcp_clients"] += 1
        channel = f"tcp{self.io['tcp_clients']}"
        self._tcp_writers[channel] = writer
        try:
            while True:
                data = await reader.read(65536)
                if not data:
                    break
                self.uplinks.offer(self._now(), channel, data)
        except (ConnectionError, OSError):
            pass
        finally:
            self._drop_tcp(channel)

    def _drop_tcp(self, channel: str) -> None:
        writer = self._tcp_writers.pop(channel, None)
        self.uplinks.drop(channel)
        self.core.close_channel(channel)
        if writer is not None:
            writer.close()

    def _follow_peer(self, now_s: float, addr: tuple) -> None:
        if addr == self._udp_peer:
            self._udp_peer_heard_s = now_s
        elif self._udp_peer is None or now_s - self._udp_peer_heard_s > PEER_HOLD_S:
            self._udp_peer, self._udp_peer_heard_s = addr, now_s
        else:
            self.io["peer_changes_refused"] = self.io.get("peer_changes_refused", 0) + 1

    def _transmit(self, frame: bytes) -> None:
        kind = self.endpoint.kind
        if self._serial is not None:
            return self._serial.write(frame)
        if kind == "tcpin":
            if not self._tcp_writers:
                self.io["tx_no_peer"] += 1
            for channel, w in list(self._tcp_writers.items()):
                if w.transport.get_write_buffer_size() > TCP_WRITE_BUFFER_LIMIT:
                    self._drop_tcp(channel)
                    continue
                w.write(frame)
                self.io["tx_datagrams"] += 1
            return
        peer = (self.endpoint.host, self.endpoint.port) if kind == "udpout" else self._udp_peer
        peers = [p for p in (peer, *self.also_to) if p is not None]
        if not peers or self._udp is None:
            self.io["tx_no_peer"] += 1
            return
        for to in peers:
            try:
                self._udp.sendto(frame, to)
                self.io["tx_datagrams"] += 1
            except OSError:
                self.io["tx_errors"] += 1

    async def _open(self) -> Any:
        loop = asyncio.get_running_loop()
        ep = self.endpoint
        if ep.kind == "serial":  # a byte stream as a TCP client's: frames may span reads
            self._serial = SerialPort(ep.host, ep.port, lambda data: self.uplinks.offer(self._now(), SERIAL, data),
                                      self.io)
            return self._serial.open(loop)
        if ep.kind == "tcpin":
            server = await asyncio.start_server(self._serve_tcp_client, ep.host, ep.port)
            self.bound_port = server.sockets[0].getsockname()[1]
            return server
        loopback = all(_is_loopback(h) for h, _ in ((ep.host, ep.port), *self.also_to))
        local = (ep.host, ep.port) if ep.kind == "udpin" else ("127.0.0.1" if loopback else "0.0.0.0", 0)
        self._udp, _ = await loop.create_datagram_endpoint(lambda: _Udp(self), local_addr=local)
        try:  # as deep as the station's: a burst or a flood must not overflow it while a tick runs
            self._udp.get_extra_info("socket").setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RCVBUF_BYTES)
        except OSError:
            pass
        self.bound_port = self._udp.get_extra_info("sockname")[1]
        return self._udp

    # ---------------------------------------------------------------- the loop

    def _step(self, now_s: float) -> None:
        """One plant tick: deliver due uplink packets, poll the core, pass frames to the downlink."""
        self.uplinks.deliver(now_s, lambda channel, packet: self._hand(now_s, channel, packet))
        try:
            frames = self.core.poll(now_s)
        except Exception:
            self._internal_error()
            frames = []
        for f in frames:
            self.downlink.send(now_s, f)
        for _, f in self.downlink.poll(now_s):
            self._transmit(f)

    def _hand(self, now_s: float, channel: str, packet: bytes) -> None:
        """One due uplink packet to the core; on UDP, a valid frame of our station moves the
        reply address to its sender (``_follow_peer``)."""
        core = self.core
        try:
            if channel in self._addr_of:
                sent_by = self._addr_of[channel].pop(id(packet), None)
                addr = sent_by[1] if sent_by is not None and sent_by[0] is packet else None
                core.receive(now_s, packet)
                if core.from_gcs and addr is not None:
                    self._follow_peer(now_s, addr)
            else:
                core.receive_stream(now_s, packet, channel)
        except Exception:
            self._internal_error()

    def _internal_error(self) -> None:
        self.io["internal_errors"] += 1
        if self.io["internal_errors"] <= 3:  # our bug: say so, keep flying
            self.log(json.dumps({"event": "internal_error", "traceback": traceback.format_exc()}))

    async def run(self) -> int:
        """Serve until SIGINT/SIGTERM or ``duration_s``; print stats; return the exit code."""
        loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                loop.add_signal_handler(sig, self._stop.set)
            except (NotImplementedError, RuntimeError):
                pass
        handle = await self._open()
        self.load_signing_state()
        self.realtime = enter_realtime(self.realtime_request,
                                       lambda line: print(f"rps-emu: {line}", file=sys.stderr, flush=True))
        if self.realtime_request is not None:
            self.log(json.dumps({"event": "realtime", "line": self.realtime.line(), **self.realtime.as_dict()}))
        self._t_boot = self.clock()
        self.tick_stats.start()
        self.log(json.dumps({"event": "ready", "endpoint": str(self.endpoint), "bound_port": self.bound_port,
                             "sysid": self.core.sysid, "plant_rate_hz": 1.0 / self.core.vehicle.dt_s,
                             "plant": self.plant}))
        try:
            await self._tick_loop()
        finally:
            handle.close()
            for channel in list(self._tcp_writers):
                self._drop_tcp(channel)
            self.save_signing_state()
            self.log(json.dumps(self.stats("exit")))
        return 0

    async def _tick_loop(self) -> None:
        dt = self.core.vehicle.dt_s
        k = 0
        next_stats_s = self.stats_interval_s if self.stats_interval_s > 0 else math.inf
        next_save_s = SIGNING_SAVE_S
        while not self._stop.is_set():
            k += 1
            wait_s = k * dt - self._now()
            await asyncio.sleep(wait_s if wait_s > 0 else 0)
            now_s = self._now()
            k = self.tick_stats.tick(k, now_s, dt)
            self._step(now_s)
            if now_s >= next_stats_s:
                self.core.load_permille = self.tick_stats.load_permille(now_s)
                self.log(json.dumps(self.stats("stats")))
                next_stats_s += self.stats_interval_s
            if now_s >= next_save_s:
                self.save_signing_state()
                next_save_s = now_s + SIGNING_SAVE_S
            if self.duration_s is not None and now_s >= self.duration_s:
                break

    def load_signing_state(self) -> None:
        self.signing_file.load()

    def save_signing_state(self) -> None:
        self.signing_file.save()

    def stats(self, event: str) -> dict:
        out = self.tick_stats.summary(event, self._now(), self.core, self.io, self.downlink, self.uplinks.models)
        if event == "exit":
            out["realtime"] = self.realtime.as_dict() if self.realtime is not None else None
        return out
