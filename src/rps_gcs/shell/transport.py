"""The byte pipes to the vehicle: UDP (udpin: bind and reply to the followed vehicle; udpout:
send to a fixed address), TCP (tcp: connect and retry; tcpin: listen, the newest client wins) and
a serial device. Each hands received bytes to ``on_bytes(data, addr, stream)`` and takes whole
frames to send; none of them parses MAVLink (the endpoint does).

UDP reads everything the socket holds at each wake-up and hands it over at once
(``on_batch([(data, addr, late_s), ...])``), each datagram with how long it waited in the kernel
(its SO_TIMESTAMPNS receive stamp against the wall clock now; 0 where the kernel gives none): a
station that fell behind sees its backlog as one batch of old datagrams, not as fresh ones one
at a time."""

from __future__ import annotations

import asyncio
import errno
import os
import socket
import struct
import sys
import time
from typing import Callable

from rps_gcs.connection import Endpoint

UDP_RCVBUF_BYTES = 4 << 20  # the kernel caps it at net.core.rmem_max
TCP_RETRY_S = 0.5
TCP_WRITE_BUFFER_LIMIT = 1 << 20  # a stream peer that stops reading: frames are dropped, not queued
# udpin: another address is adopted only after the current peer has been silent this long (on
# an unsigned link a spoofed HEARTBEAT of our vehicle's sysid is a valid frame; signing closes it)
PEER_HOLD_S = 1.0
# one wake-up reads at most this many datagrams (a slice of garbage parses in a few ms:
# docs/reliability.md), so a deep backlog is drained in slices with the due control ticks between them
# (the real-time loop still blocks now and then: realtime.BlockingSelector)
MAX_DATAGRAMS_PER_WAKE = 64
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35 if sys.platform.startswith("linux") else None)
_TIMESPEC = struct.Struct("@qq")

OnBytes = Callable[[bytes, object, bool], None]
EventFn = Callable[..., None]  # (text, level="INFO", key=None)


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, on_datagram):
        self.on_datagram = on_datagram

    def datagram_received(self, data, addr):
        self.on_datagram(data, addr)

    def error_received(self, exc):  # ICMP port unreachable while the vehicle is down: harmless
        pass


async def open_datagrams(loop, on_datagram, host: str, port: int):
    """A UDP socket bound to host:port handing each datagram to ``on_datagram(data, addr)``."""
    transport, _ = await loop.create_datagram_endpoint(lambda: _Datagrams(on_datagram), local_addr=(host, port))
    return transport


_WHY = {errno.EADDRINUSE: "address already in use (another program listens there: QGroundControl, MAVProxy, "
                          "another rps-gcs? use another port, or udpout: to send to it)",
        errno.EADDRNOTAVAIL: "not an address of this machine (0.0.0.0 listens on every interface)",
        errno.EACCES: "permission denied (a port below 1024, or a serial device: the dialout group?)",
        errno.ENOENT: "no such device", errno.ECONNREFUSED: "connection refused"}


class OpenError(Exception):
    """A pipe could not be opened: one line naming the option, the address and why (rps-gcs exits 2)."""

    def __init__(self, option: str, endpoint: Endpoint, exc: OSError):
        why = _WHY.get(exc.errno) if isinstance(exc.errno, int) else None
        if why is None and isinstance(exc, socket.gaierror):
            why = f"unknown host {endpoint.host!r}"
        super().__init__(f"{option} {endpoint}: {why or exc.strerror or exc}")


async def opened(option: str, endpoint: Endpoint, pending):
    """Await ``pending`` (a pipe being opened); an OSError becomes an :class:`OpenError`."""
    try:
        return await pending
    except OSError as exc:
        raise OpenError(option, endpoint, exc) from None


class Transport:
    """What the process needs of every transport."""

    def __init__(self, endpoint: Endpoint, on_bytes: OnBytes, event: EventFn, stop: asyncio.Event,
                 on_batch: Callable[[list], None] | None = None):
        self.endpoint, self.on_bytes, self.event, self.stop = endpoint, on_bytes, event, stop
        self.on_batch = on_batch or (lambda batch: [on_bytes(d, a, False) for d, a, _ in batch])
        self.errors = 0  # writes/reads the OS refused
        self.full_reads = 0  # wake-ups that found a full slice waiting (a backlog or a flood; datagrams)
        self.peer_changes_refused = 0  # udpin: another address claiming to be the vehicle
        self.tx_bytes_dropped = 0  # serial: bytes the port did not take (its buffer full: a stalled radio)

    async def open(self, loop) -> None:
        raise NotImplementedError

    def send(self, frames: list[bytes]) -> int:
        """Send whole frames; returns how many were dropped (a stalled stream)."""
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def heard_target(self, now_s: float, addr) -> None:
        """A valid frame of the followed vehicle came from ``addr`` (udpin follows it)."""

    async def drain(self) -> None:
        """Let queued bytes go out before closing (streams)."""


class UdpTransport(Transport):
    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.sock: socket.socket | None = None
        self._loop = None
        self.stamped = False  # the kernel stamps each datagram's arrival (SO_TIMESTAMPNS)
        self.peer: tuple[str, int] | None = None  # udpin: where the followed vehicle talks from
        self._peer_heard_s = float("-inf")

    async def open(self, loop) -> None:
        c = self.endpoint
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        # a deep receive buffer: a burst (or a flood of garbage to parse) must not cost
        # telemetry to socket-buffer overflow while the loop is busy
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RCVBUF_BYTES)
        if SO_TIMESTAMPNS is not None:
            try:
                sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
                self.stamped = True
            except OSError:
                pass
        try:
            if c.kind == "udpin":
                sock.bind((c.host, c.port))
            else:
                sock.bind(("127.0.0.1" if c.host.startswith("127.") else "0.0.0.0", 0))
        except OSError:
            sock.close()
            raise
        sock.setblocking(False)
        self.sock, self._loop = sock, loop
        loop.add_reader(sock.fileno(), self._readable)

    def _readable(self) -> None:
        batch = []
        anc = socket.CMSG_SPACE(_TIMESPEC.size) if self.stamped else 0
        for _ in range(MAX_DATAGRAMS_PER_WAKE):
            try:
                data, ancdata, _flags, addr = self.sock.recvmsg(65535, anc)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # ICMP port unreachable while the vehicle is down: harmless
                continue
            batch.append((data, addr, _waited_s(ancdata)))
        if len(batch) == MAX_DATAGRAMS_PER_WAKE:
            self.full_reads += 1
        if batch:
            self.on_batch(batch)

    def send(self, frames: list[bytes]) -> int:
        dest = self.peer if self.endpoint.kind == "udpin" else (self.endpoint.host, self.endpoint.port)
        if self.sock is None or dest is None:
            return 0  # udpin: nobody to talk to until the vehicle speaks
        dropped = 0
        for fr in frames:
            try:
                self.sock.sendto(fr, dest)
            except (BlockingIOError, InterruptedError):  # the send buffer is full: a datagram lost
                dropped += 1
            except OSError:  # no route, refused by ICMP: the vehicle may be down
                self.errors += 1
        return dropped

    def close(self) -> None:
        if self.sock is not None:
            self._loop.remove_reader(self.sock.fileno())
            self.sock.close()
            self.sock = None

    def heard_target(self, now_s: float, addr) -> None:
        if self.endpoint.kind != "udpin":
            return
        if addr == self.peer:
            self._peer_heard_s = now_s
        elif self.peer is None or now_s - self._peer_heard_s > PEER_HOLD_S:
            if self.peer is not None:
                self.event(f"udpin: vehicle now at {addr[0]}:{addr[1]} (was {self.peer[0]}:{self.peer[1]})", "WARN")
            self.peer, self._peer_heard_s = addr, now_s
        else:
            self.peer_changes_refused += 1
            self.event(f"udpin: frames of our vehicle's sysid from {addr[0]}:{addr[1]} while it talks from "
                       f"{self.peer[0]}:{self.peer[1]}: ignored as the reply address (spoofed?)", "WARN",
                       key="peer_changes_refused")


class TcpTransport(Transport):
    def __init__(self, *a):
        super().__init__(*a)
        self.writer: asyncio.StreamWriter | None = None  # the current stream
        self._closers: list = []

    async def open(self, loop) -> None:
        c = self.endpoint
        if c.kind == "tcpin":
            server = await asyncio.start_server(self._session, c.host, c.port)
            self._closers = [server.close]
        else:
            self._closers = [asyncio.create_task(self._connect_loop()).cancel]

    def send(self, frames: list[bytes]) -> int:
        if self.writer is None or self.writer.is_closing():
            return 0
        if self.writer.transport.get_write_buffer_size() > TCP_WRITE_BUFFER_LIMIT:
            return len(frames)
        self.writer.write(b"".join(frames))
        return 0

    async def drain(self) -> None:
        if self.writer is not None and not self.writer.is_closing():
            await asyncio.wait_for(self.writer.drain(), 1.0)

    def close(self) -> None:
        self._close_writer()
        for close in self._closers:
            close()

    def _close_writer(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None

    async def _session(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        """One TCP stream (an accepted client, or our own connection): the newest one wins."""
        self._close_writer()
        self.writer = writer
        self.event(f"tcp: connected to {writer.get_extra_info('peername')}")
        try:
            while not self.stop.is_set():
                data = await reader.read(65536)
                if not data:
                    break
                self.on_bytes(data, None, True)
        except (ConnectionError, OSError):
            pass
        finally:
            if self.writer is writer:
                self.writer = None
                self.event("tcp: connection closed", "WARN")
            writer.close()

    async def _connect_loop(self) -> None:
        c = self.endpoint
        warned = False
        while not self.stop.is_set():
            try:
                reader, writer = await asyncio.open_connection(c.host, c.port)
            except OSError as exc:
                if not warned:
                    self.event(f"tcp:{c.host}:{c.port}: {exc.strerror or exc}; retrying every {TCP_RETRY_S} s",
                               "WARN")
                    warned = True
                await asyncio.sleep(TCP_RETRY_S)
                continue
            await self._session(reader, writer)
            await asyncio.sleep(TCP_RETRY_S)


class SerialTransport(Transport):
    def __init__(self, *a):
        super().__init__(*a)
        self.serial = None
        self._loop = None

    async def open(self, loop) -> None:
        import serial  # pyserial, only when a serial device is used

        self.serial = serial.Serial(self.endpoint.host, self.endpoint.port, timeout=0, write_timeout=0)
        self._loop = loop
        loop.add_reader(self.serial.fileno(), self._readable)

    def _readable(self) -> None:
        try:
            data = self.serial.read(4096)
        except OSError as exc:
            self.errors += 1
            self.event(f"serial read failed: {exc!r}", "ERROR")
            return
        if data:
            self.on_bytes(data, None, True)

    def send(self, frames: list[bytes]) -> int:
        """Non-blocking: what the port's buffer does not take now is dropped,
        never queued behind newer commands; a frame cut short counts as dropped (and its tail
        as junk to the autopilot's parser, which resynchronises on the next frame)."""
        if self.serial is None or not frames:
            return 0
        data = b"".join(frames)
        try:  # os.write on pyserial's non-blocking descriptor: its write() spins while the buffer is full
            written = os.write(self.serial.fileno(), data)
        except BlockingIOError:
            written = 0
        except OSError:
            self.errors += 1
            written = 0
        if written >= len(data):
            return 0
        self.tx_bytes_dropped += len(data) - written
        ends, n = [], 0
        for fr in frames:
            n += len(fr)
            ends.append(n)
        return sum(1 for end in ends if end > written)

    def close(self) -> None:
        if self.serial is not None:
            self._loop.remove_reader(self.serial.fileno())
            self.serial.close()


def _waited_s(ancdata) -> float:
    """How long a datagram waited in the kernel: now minus its SO_TIMESTAMPNS stamp (wall clock)."""
    for level, kind, data in ancdata:
        if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(data) >= _TIMESPEC.size:
            sec, nsec = _TIMESPEC.unpack_from(data)
            return max(time.time() - (sec + nsec * 1e-9), 0.0)
    return 0.0


def make_transport(endpoint: Endpoint, on_bytes: OnBytes, event: EventFn, stop: asyncio.Event,
                   on_batch: Callable[[list], None] | None = None) -> Transport:
    kinds = {"udpin": UdpTransport, "udpout": UdpTransport, "tcp": TcpTransport, "tcpin": TcpTransport,
             "serial": SerialTransport}
    if endpoint.kind not in kinds:
        raise ValueError(f"rps-gcs does not speak {endpoint.kind}")
    return kinds[endpoint.kind](endpoint, on_bytes, event, stop, on_batch)
