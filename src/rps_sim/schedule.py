"""A link direction's deliveries decided before the run: the lockstep's link.

A link (FixedDelay or the netem model) decides when each packet arrives from the send times
and sizes alone, never from what the packet carries. In lockstep the send times are known in
advance (telemetry every ``1/telemetry_rate_hz``, one command per control tick), so the whole
delivery schedule of a run is computed once, by driving the link object itself, and the
closed loop (the reference loop and the fast one alike) consumes it as two arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rps_vehicle_emu.link.delay import EPS_S


@dataclass(frozen=True)
class LinkSchedule:
    """Deliveries in delivery order: ``packet[j]`` (the index of the send) arrives at
    ``deliver_t_s[j]``. A lost packet is absent, a duplicated one appears twice."""

    deliver_t_s: np.ndarray  # float64[m], non-decreasing
    packet: np.ndarray  # int64[m]

    def __len__(self) -> int:
        return len(self.packet)


def drive(link, send_t_s: np.ndarray) -> LinkSchedule:
    """The schedule ``link`` gives to packets sent at ``send_t_s`` (non-decreasing), sizes
    aside: :func:`drive_frames` with zero-byte packets."""
    return drive_frames(link, send_t_s, np.zeros(len(send_t_s), dtype=np.int64))[0]


class ScheduleReader:
    """Walks a schedule in time: ``due(t)`` returns the packets delivered by ``t`` (the same
    round-off allowance as the links' own ``poll``)."""

    def __init__(self, schedule: LinkSchedule):
        self._t = schedule.deliver_t_s.tolist()
        self._p = schedule.packet.tolist()
        self._i = 0

    def next_s(self) -> float | None:
        return self._t[self._i] if self._i < len(self._t) else None

    def due(self, t_s: float) -> list[tuple[float, int]]:
        i, out = self._i, []
        while i < len(self._t) and self._t[i] <= t_s + EPS_S:
            out.append((self._t[i], self._p[i]))
            i += 1
        self._i = i
        return out


class _Frame(bytes):
    """A packet of a given size that remembers which send it is: the link sees its length (for
    ``rate``); a corrupted copy comes back as plain bytes, which the receiver's CRC drops."""

    index: int


def drive_frames(link, send_t_s: np.ndarray, size_bytes: np.ndarray) -> tuple[LinkSchedule, int]:
    """The schedule ``link`` gives to packets of ``size_bytes`` sent at ``send_t_s``
    (non-decreasing): before each send, what is due by then is taken out, as a receiver polling
    at least that often would, so a queue limit sees the packets still held. Corrupted deliveries
    are left out (a MAVLink receiver's CRC drops them). Returns (schedule, corrupted deliveries)."""
    t_out: list[float] = []
    p_out: list[int] = []
    corrupted = 0

    def take(due) -> None:
        nonlocal corrupted
        for t_arr, pkt in due:
            if isinstance(pkt, _Frame):
                t_out.append(t_arr)
                p_out.append(pkt.index)
            else:
                corrupted += 1

    for i, (t, n) in enumerate(zip(send_t_s.tolist(), size_bytes.tolist())):
        take(link.poll(t))
        frame = _Frame(n)
        frame.index = i
        link.send(t, frame)
    take(link.poll(float("inf")))
    return LinkSchedule(np.array(t_out, dtype=np.float64), np.array(p_out, dtype=np.int64)), corrupted
