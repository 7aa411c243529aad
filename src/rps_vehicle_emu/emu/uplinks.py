"""The emulator's input queues: one uplink link model per input channel ("udp", or one per
TCP client), bounded in packets and in bytes, and the hand-over of due packets to the core
within a wall-time budget per plant tick (so a burst of junk cannot stall the plant clock).
"""

from __future__ import annotations

from collections import deque
from typing import Any, Callable

UPLINK_QUEUE_LIMIT = 20_000  # packets held in an uplink model; beyond this a flood is dropped
UPLINK_QUEUE_BYTES = 16 << 20  # and bytes: 20 000 junk datagrams of 65 kB were 1.3 GB
# wall time one plant tick may spend handing due uplink packets to the core; the rest wait for
# the next tick (still counted against the queue's byte budget). Parsing a 65 kB junk datagram
# is slow in pymavlink: a queue full of them due at once stalled the plant loop for seconds
DELIVERY_BUDGET_S = 0.001


class UplinkQueues:
    """``make_uplink(channel)`` builds a channel's link model on its first packet; ``clock()``
    is the wall clock the delivery budget is measured on; drops and deferrals count in ``io``."""

    def __init__(self, make_uplink: Callable[[str], Any], clock: Callable[[], float], io: dict[str, int]):
        self.make_uplink = make_uplink
        self.clock = clock
        self.io = io
        self.models: dict[str, Any] = {}
        self.bytes_held: dict[str, int] = {}  # bytes held in each uplink model (and pending)
        self.pending: dict[str, deque] = {}  # due packets not yet handed to the core (budget)

    def _model(self, channel: str):
        up = self.models.get(channel)
        if up is None:
            up = self.models[channel] = self.make_uplink(channel)
        return up

    def offer(self, now_s: float, channel: str, data: bytes) -> None:
        """One packet received on ``channel``: into its link model, or dropped over the budgets."""
        up = self._model(channel)
        held = self.bytes_held.get(channel, 0)
        waiting = len(up) + len(self.pending.get(channel, ()))
        if waiting >= UPLINK_QUEUE_LIMIT or held + len(data) > UPLINK_QUEUE_BYTES:
            self.io["rx_dropped_queue"] += 1
            return
        # a duplicating link may deliver more than this; the count floors at 0 (deliver)
        self.bytes_held[channel] = held + len(data)
        up.send(now_s, bytes(data))

    def deliver(self, now_s: float, hand: Callable[[str, bytes], None]) -> None:
        """Hand the packets due at ``now_s`` to ``hand(channel, packet)``, at least one per
        channel and then only while the tick's wall-time budget lasts."""
        budget_end = self.clock() + DELIVERY_BUDGET_S
        for channel, up in list(self.models.items()):
            pending = self.pending.setdefault(channel, deque())
            pending.extend(up.poll(now_s))
            delivered = 0
            while pending:
                if delivered and self.clock() > budget_end:  # one per channel and tick: it drains
                    self.io["rx_deferred_ticks"] += 1
                    break
                _, packet = pending.popleft()
                delivered += 1
                # the budget counts a packet until the core has it (a duplicating link may
                # deliver more than was queued: the count floors at 0)
                self.bytes_held[channel] = max(0, self.bytes_held.get(channel, 0) - len(packet))
                hand(channel, packet)

    def drop(self, channel: str) -> None:
        """Forget a closed channel and everything queued on it."""
        self.models.pop(channel, None)
        self.bytes_held.pop(channel, None)
        self.pending.pop(channel, None)
