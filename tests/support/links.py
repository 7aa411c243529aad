"""Test-only UDP peers on 127.0.0.1: a rate-limited sender of (bad) datagrams, and
``SwitchingRelay``, a relay between a vehicle and a station whose one-way delay follows a schedule
and which can black out both directions (rps-netem's model is fixed for a run)."""

from __future__ import annotations

import heapq
import os
import selectors
import socket
import threading
import time

from tests.support.busy_host import can_realtime
from tests.support.ports import HOST


class Sender(threading.Thread):
    """Send ``datagrams`` to ``addr`` at about ``rate_hz``, from one socket, until done or
    ``deadline_s`` (monotonic). ``sent`` counts what left."""

    def __init__(self, addr: tuple[str, int], datagrams: list[bytes], rate_hz: float, deadline_s: float):
        super().__init__(daemon=True)
        self.addr, self.datagrams, self.rate_hz, self.deadline_s = addr, datagrams, rate_hz, deadline_s
        self.sent = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((HOST, 0))

    def run(self) -> None:
        # This thread only (Linux policies are per thread) at SCHED_FIFO 10 where permitted: at
        # normal priority beside two CPU hogs it sent 19 620 of 50 000 in its window. 10 is below
        # the processes under test (20, --realtime), so the flood never preempts what it floods;
        # the loop sleeps between batches and ends at the deadline.
        if can_realtime():
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
            except OSError:
                pass
        t0 = time.monotonic()
        batch = max(1, int(self.rate_hz / 200))
        for i in range(0, len(self.datagrams), batch):
            now = time.monotonic()
            if now > self.deadline_s:
                break
            lag = t0 + i / self.rate_hz - now
            if lag > 0:
                time.sleep(lag)
            for d in self.datagrams[i:i + batch]:
                try:
                    self.sock.sendto(d, self.addr)
                    self.sent += 1
                except OSError:  # e.g. ENOBUFS or a refused port while a process restarts
                    pass
        self.sock.close()


class SwitchingRelay(threading.Thread):
    """A UDP relay between a vehicle (udpout to ``vehicle_port``) and a station (udpin on
    ``station_port``) whose one-way delay is ``delay_at(t)`` seconds, ``t`` = time since
    the vehicle's first datagram (so the phases do not depend on how long the processes took
    to start on a loaded machine), the same both ways. Each direction is a FIFO (a packet never overtakes one sent
    before it, like a link buffer draining). ``blackout(t0, t1)`` drops everything in
    [t0, t1). Test-only: rps-netem's model is fixed for a run."""

    def __init__(self, station_port: int, delay_at, blackouts: tuple[tuple[float, float], ...] = ()):
        super().__init__(daemon=True)
        self.delay_at = delay_at
        self.blackouts = blackouts
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind((HOST, 0))
        self.station_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.station_side.bind((HOST, 0))
        self.vehicle_port = self.vehicle_side.getsockname()[1]
        self.station_addr = (HOST, station_port)
        self.vehicle_addr: tuple[str, int] | None = None
        self._heap: list = []
        self._seq = 0
        self._last_due = {"up": 0.0, "down": 0.0}
        self._halt = threading.Event()
        self.t0: float | None = None  # set by the vehicle's first datagram
        self.counts = {"up": 0, "down": 0, "dropped": 0}

    def _queue(self, direction: str, data: bytes) -> None:
        if self.t0 is None:
            self.t0 = time.monotonic()
        t = time.monotonic() - self.t0
        if any(a <= t < b for a, b in self.blackouts):
            self.counts["dropped"] += 1
            return
        due = max(t + self.delay_at(t), self._last_due[direction])
        self._last_due[direction] = due
        self._seq += 1
        heapq.heappush(self._heap, (due, self._seq, direction, data))
        self.counts[direction] += 1

    def run(self) -> None:
        sel = selectors.SelectSelector()
        sel.register(self.vehicle_side, selectors.EVENT_READ, "down")
        sel.register(self.station_side, selectors.EVENT_READ, "up")
        while not self._halt.is_set():
            t = time.monotonic() - (self.t0 or time.monotonic())
            timeout = 0.05 if not self._heap else max(0.0, min(0.05, self._heap[0][0] - t))
            for key, _ in sel.select(timeout):
                sock = key.fileobj
                try:
                    data, addr = sock.recvfrom(65536)
                except OSError:
                    continue
                if key.data == "down":
                    self.vehicle_addr = addr
                elif self.t0 is None:
                    continue  # nothing to relay to before the vehicle spoke
                self._queue(key.data, data)
            t = time.monotonic() - (self.t0 or time.monotonic())
            while self._heap and self._heap[0][0] <= t:
                _, _, direction, data = heapq.heappop(self._heap)
                try:
                    if direction == "down":
                        self.station_side.sendto(data, self.station_addr)
                    elif self.vehicle_addr is not None:
                        self.vehicle_side.sendto(data, self.vehicle_addr)
                except OSError:
                    pass
        sel.close()
        self.vehicle_side.close()
        self.station_side.close()

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5)
