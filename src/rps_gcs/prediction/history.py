"""What the station has sent: a piecewise-constant command history, by station send time."""

from __future__ import annotations

import bisect

PRUNE_AFTER = 64  # record() prunes once more than this many entries lie before the cut (amortised)


class CommandHistory:
    """Commands u_k sent at station times t_k; u_k holds until t_{k+1}. Old entries beyond
    ``keep_s`` are pruned so a long session does not grow memory."""

    def __init__(self, u_initial: float = 0.0, keep_s: float = 5.0):
        self._t: list[float] = [float("-inf")]
        self._u: list[float] = [u_initial]
        self.keep_s = keep_s

    def record(self, t_s: float, u: float) -> None:
        if t_s < self._t[-1]:
            raise ValueError(f"commands must be recorded in time order ({t_s} < {self._t[-1]})")
        self._t.append(t_s)
        self._u.append(u)
        cut = bisect.bisect_right(self._t, t_s - self.keep_s) - 1
        if cut > PRUNE_AFTER:  # amortised pruning; keep the entry in force at the cut
            del self._t[1:cut]
            del self._u[1:cut]
            self._t[0] = float("-inf")

    @property
    def first_record_s(self) -> float | None:
        """The send time of the oldest command kept (None before the first)."""
        return self._t[1] if len(self._t) > 1 else None

    def value_at(self, t_s: float) -> float:
        return self._u[bisect.bisect_right(self._t, t_s) - 1]

    def segments(self, t0_s: float, t1_s: float) -> list[tuple[float, float]]:
        """[(duration_s, u), ...] covering [t0, t1) in order."""
        if t1_s <= t0_s:
            return []
        i = bisect.bisect_right(self._t, t0_s) - 1
        out = []
        t = t0_s
        n = len(self._t)
        while t < t1_s:
            t_next = self._t[i + 1] if i + 1 < n else float("inf")
            end = min(t_next, t1_s)
            if end > t:
                out.append((end - t, self._u[i]))
            t = end
            i += 1
        return out
