"""What the station aimed the vehicle at, by the time each command acts on it (sent + uplink +
the vehicle's dead time): a sample measured at t is judged against the reference the station flew
for t, so an integral of the *measured* error removes a real steady offset, whatever the
prediction's own bias, and does not count the link's unavoidable lag as error.

Written once, as arithmetic on two arrays that are never shifted (the aims are records
[head, n) of ``aim_t``/``aim_v``), so the fast engine compiles these very functions
(rps_sim/fast/station.py); Aims wraps them for the station.
"""

from __future__ import annotations


def aims_record(aim_t, aim_v, head: int, n: int, acts_at_s: float, theta_c_rad: float,
                keep_s: float) -> tuple[int, int]:
    """Append the aim acting from ``acts_at_s`` (only if later than the newest; the arrays must
    have room) and forget those superseded more than ``keep_s`` before it; the new (head, n)."""
    if n == head or acts_at_s > aim_t[n - 1]:
        aim_t[n] = acts_at_s
        aim_v[n] = theta_c_rad
        n += 1
    while n - head > 1 and aim_t[head + 1] < acts_at_s - keep_s:
        head += 1
    return head, n


def aims_at(aim_t, aim_v, head: int, n: int, t_s: float) -> tuple[int, bool, float]:
    """(new head, found, the aim in force at ``t_s``): not found before the first aim. ``t_s``
    never decreases from call to call, so aims superseded before it are dropped."""
    while n - head > 1 and aim_t[head + 1] <= t_s:
        head += 1
    if n > head and aim_t[head] <= t_s:
        return head, True, aim_v[head]
    return head, False, 0.0


class Aims:
    """The aims over lists, compacted when the forgotten part is most of them."""

    def __init__(self, keep_s: float = 30.0, capacity: int = 256):
        self.keep_s = keep_s  # bounded while no sample comes to consume them (telemetry lost)
        self._t: list[float] = [0.0] * capacity
        self._v: list[float] = [0.0] * capacity
        self._head = self._n = 0

    def record(self, acts_at_s: float, theta_c_rad: float) -> None:
        if self._n == len(self._t):
            self._make_room()
        self._head, self._n = aims_record(self._t, self._v, self._head, self._n, acts_at_s, theta_c_rad,
                                          self.keep_s)

    def _make_room(self) -> None:
        kept = self._n - self._head
        if kept > len(self._t) // 2:
            self._t.extend([0.0] * len(self._t))
            self._v.extend([0.0] * len(self._v))
        self._t[:kept] = self._t[self._head:self._n]
        self._v[:kept] = self._v[self._head:self._n]
        self._head, self._n = 0, kept

    def __len__(self) -> int:
        return self._n - self._head

    @property
    def capacity(self) -> int:
        return len(self._t)

    def at(self, t_s: float) -> float | None:
        """The aim in force at ``t_s`` (None before the first); ``t_s`` never decreases."""
        self._head, found, aim = aims_at(self._t, self._v, self._head, self._n, t_s)
        return aim if found else None
