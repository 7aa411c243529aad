"""A fixed-delay link direction: the minimal link core.

Interface shared with the netem-style model: ``send(now_s, packet)`` queues a packet,
``poll(now_s)`` returns ``[(deliver_at_s, packet), ...]`` due by ``now_s`` in delivery
order, ``next_delivery_s()`` tells a scheduler when to look again.
"""

from __future__ import annotations

from collections import deque
from typing import Any

EPS_S = 1e-9  # float round-off between a sum of ticks and its product


class FixedDelay:
    def __init__(self, delay_s: float):
        if not delay_s >= 0.0:
            raise ValueError(f"delay_s must be >= 0, got {delay_s!r}")
        self.delay_s = float(delay_s)
        self._queue: deque[tuple[float, Any]] = deque()  # FIFO: a fixed delay keeps order
        self.sent = 0
        self.delivered = 0

    def send(self, now_s: float, packet: Any) -> None:
        self._queue.append((now_s + self.delay_s, packet))
        self.sent += 1

    def poll(self, now_s: float) -> list[tuple[float, Any]]:
        out = []
        q = self._queue
        while q and q[0][0] <= now_s + EPS_S:
            out.append(q.popleft())
        self.delivered += len(out)
        return out

    def next_delivery_s(self) -> float | None:
        return self._queue[0][0] if self._queue else None

    def __len__(self) -> int:
        return len(self._queue)
