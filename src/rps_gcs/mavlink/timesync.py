"""Clock offset and round-trip time from TIMESYNC (PX4's convention), pure.

A request carries tc1 = 0 and ts1 = our time [ns]; the reply mirrors ts1 and sets tc1 to the
responder's time. RTT = now - ts1; offset (station - vehicle) = (ts1 + now)/2 - tc1, which
assumes a symmetric link: an asymmetry (d_up - d_down) biases the offset by half of it.
The estimate keeps the lowest-RTT sample of a sliding window: queueing only ever adds delay,
so the fastest exchange is the least disturbed.

An offset that jumps from the last one taken by more than the two exchanges' delays can explain
(half of each round trip, plus ``JUMP_MARGIN_S``) is refused and counted: the vehicle's clock does
not leap (a reboot sends it back to zero, which the station handles as a restart), so a leap is
a forged or broken reply, and the last good offset stays.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

JUMP_MARGIN_S = 0.1  # ms stamps, clock drift over a window, the responder's own processing


@dataclass(frozen=True)
class SyncSample:
    t_s: float
    rtt_s: float
    offset_s: float  # station clock minus vehicle clock


class TimesyncEstimator:
    def __init__(self, window: int = 8, max_age_s: float = 30.0, outstanding: int = 64):
        self._samples: deque[SyncSample] = deque(maxlen=window)
        self._sent: deque[int] = deque(maxlen=outstanding)  # ts1 of our requests not yet answered
        self.max_age_s = max_age_s
        self.replies = 0
        self.rejected = 0
        self.jumps_refused = 0
        self.last_jump: tuple[float, float] | None = None  # (when, by how much [s]) the last refused leap

    def on_request(self, ts1_ns: int) -> None:
        """Record a request we sent, so that only its reply is taken (anyone on the link can
        send a TIMESYNC with tc1 != 0; a stranger's would corrupt the offset and RTT)."""
        self._sent.append(ts1_ns)

    def on_reply(self, now_s: float, ts1_ns: int, tc1_ns: int) -> SyncSample | None:
        """Feed a TIMESYNC reply received at ``now_s``; None if it is not one of ours."""
        if ts1_ns not in self._sent:
            self.rejected += 1
            return None
        self._sent.remove(ts1_ns)  # a duplicated reply counts once
        sent_s = ts1_ns * 1e-9
        rtt = now_s - sent_s
        if not 0.0 <= rtt < 30.0 or tc1_ns <= 0:
            self.rejected += 1
            return None
        s = SyncSample(now_s, rtt, 0.5 * (sent_s + now_s) - tc1_ns * 1e-9)
        ref = self._samples[-1] if self._samples else None
        if ref is not None and abs(s.offset_s - ref.offset_s) > JUMP_MARGIN_S + 0.5 * (s.rtt_s + ref.rtt_s):
            self.jumps_refused += 1
            self.last_jump = (now_s, s.offset_s - ref.offset_s)
            return None
        self._samples.append(s)
        self.replies += 1
        return s

    def best(self, now_s: float) -> SyncSample | None:
        fresh = [s for s in self._samples if now_s - s.t_s <= self.max_age_s]
        return min(fresh, key=lambda s: s.rtt_s) if fresh else None

    def latest(self) -> SyncSample | None:
        return self._samples[-1] if self._samples else None
