"""What the station has sent: a piecewise-constant command history, by station send time.

The history is written once, as arithmetic on two arrays that are never shifted (the functions
below: they index, compare and add, so the fast engine compiles these very functions with numba,
rps_sim/fast/history.py). The send times ``rt`` and commands ``ru`` are appended at ``n``;
``base`` says where the kept part starts. Logically the history is the list
[(-inf, u0), (rt[base], ru[base]), ..., (rt[n-1], ru[n-1])]: entry 0 holds before the first
record kept, entry i >= 1 is record ``base + i - 1``. CommandHistory wraps them for the station.
"""

from __future__ import annotations

import math

PRUNE_AFTER = 64  # record() prunes once more than this many entries lie before the cut (amortised)


def kept_bisect_right(rt, base: int, n: int, x: float) -> int:
    """bisect.bisect_right over the logical list's times (entry 0 is -inf)."""
    lo, hi = base, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < rt[mid]:
            hi = mid
        else:
            lo = mid + 1
    return 1 + lo - base


def kept_value_at(rt, ru, base: int, n: int, t: float, u0: float) -> float:
    """The command in force at ``t`` (``u0`` before the first kept record)."""
    i = kept_bisect_right(rt, base, n, t) - 1
    return u0 if i == 0 else ru[base + i - 1]


def kept_record(rt, ru, base: int, n: int, t: float, u: float, keep_s: float) -> tuple[int, int]:
    """Append (t, u) at ``n`` (the arrays must have room); returns the new (base, n). Once more than
    PRUNE_AFTER entries lie before the cut t - keep_s, the records before the one in force at the
    cut are dropped (amortised: one comparison a tick, the search only when it prunes)."""
    rt[n] = t
    ru[n] = u
    n += 1
    x = t - keep_s
    # bisect_right(x) - 1 > PRUNE_AFTER exactly when record base + PRUNE_AFTER is <= x (sorted)
    if n - base > PRUNE_AFTER and rt[base + PRUNE_AFTER] <= x:
        base = base + kept_bisect_right(rt, base, n, x) - 2
    return base, n


def kept_segments(rt, ru, base: int, n: int, t0: float, t1: float, u0: float, seg_d, seg_u) -> int:
    """The commands over [t0, t1) as segments, in order: durations into ``seg_d``, commands into
    ``seg_u`` (room for n - base + 1 each); returns their count."""
    if t1 <= t0:
        return 0
    i = kept_bisect_right(rt, base, n, t0) - 1
    t, m, length = t0, 0, 1 + n - base
    while t < t1:
        t_next = rt[base + i] if i + 1 < length else math.inf
        end = t_next if t_next < t1 else t1
        if end > t:
            seg_d[m] = end - t
            seg_u[m] = u0 if i == 0 else ru[base + i - 1]
            m += 1
        t = end
        i += 1
    return m


class CommandHistory:
    """Commands u_k sent at station times t_k; u_k holds until t_{k+1}. Old entries beyond
    ``keep_s`` are pruned so a long session does not grow memory (the arrays are compacted when
    the pruned part is most of them)."""

    def __init__(self, u_initial: float = 0.0, keep_s: float = 5.0, capacity: int = 256):
        self.u_initial, self.keep_s = u_initial, keep_s
        self._rt: list[float] = [0.0] * capacity
        self._ru: list[float] = [0.0] * capacity
        self._base = self._n = 0
        self._seg_d, self._seg_u = [0.0] * (capacity + 1), [0.0] * (capacity + 1)  # segments()' scratch

    def record(self, t_s: float, u: float) -> None:
        if self._n > self._base and t_s < self._rt[self._n - 1]:
            raise ValueError(f"commands must be recorded in time order ({t_s} < {self._rt[self._n - 1]})")
        if self._n == len(self._rt):
            self._make_room()
        self._base, self._n = kept_record(self._rt, self._ru, self._base, self._n, t_s, u, self.keep_s)

    def _make_room(self) -> None:
        """Move the kept records to the front, or double the arrays when they are most of them."""
        kept = self._n - self._base
        if kept > len(self._rt) // 2:
            self._rt.extend([0.0] * len(self._rt))
            self._ru.extend([0.0] * len(self._ru))
            self._seg_d, self._seg_u = [0.0] * (len(self._rt) + 1), [0.0] * (len(self._rt) + 1)
        self._rt[:kept] = self._rt[self._base:self._n]
        self._ru[:kept] = self._ru[self._base:self._n]
        self._base, self._n = 0, kept

    @property
    def kept(self) -> int:
        """How many records are kept (pruning keeps keep_s and up to PRUNE_AFTER more)."""
        return self._n - self._base

    @property
    def capacity(self) -> int:
        """The records the arrays hold: the memory the history takes."""
        return len(self._rt)

    @property
    def first_record_s(self) -> float | None:
        """The send time of the oldest command kept (None before the first)."""
        return self._rt[self._base] if self._n > self._base else None

    def value_at(self, t_s: float) -> float:
        return kept_value_at(self._rt, self._ru, self._base, self._n, t_s, self.u_initial)

    def segments(self, t0_s: float, t1_s: float) -> list[tuple[float, float]]:
        """[(duration_s, u), ...] covering [t0, t1) in order."""
        seg_d, seg_u = self._seg_d, self._seg_u
        m = kept_segments(self._rt, self._ru, self._base, self._n, t0_s, t1_s, self.u_initial, seg_d, seg_u)
        return list(zip(seg_d[:m], seg_u[:m]))
