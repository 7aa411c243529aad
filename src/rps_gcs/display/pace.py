"""The live picture's pace: how often a HUD frame goes to the live viewer (pure: times in, a
decision out; no rerun, no clock).

A frame that cannot be shown in time is better dropped than queued: a queued picture is a
late one, and the pilot flies on it. So the live rate drops when the station shows it is
behind, and creeps back when it is not. What the station can see of "behind":

- the time a live frame takes to hand over (its geometry and the SDK's conversion): a frame
  costing more than ``cost_share`` of its own interval is CPU the control loop needs;
- the time the live stream takes to drain into the viewer's server (a flush of the live
  stream, timed off the control loop). Measured, it says little: rerun-sdk 0.41's gRPC sink
  returned from a flush in ~1 ms even against a frozen (SIGSTOPped) server, so only a sink
  that has stopped taking data at all shows here. Kept: it costs nothing, and it is the only
  look the station has at the server.

What it cannot see: how far the browser itself is behind the server (the Rerun web viewer
reports nothing back). That lag is measured from outside, off the browser's own pixels
(bench/hud_lag.py reads the timecode every live frame carries), and the frame's wall clock is
drawn on it for the pilot to read.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class LivePace:
    """The live HUD's rate between ``min_rate_hz`` and ``max_rate_hz``: halved on a sign of
    falling behind, raised by ``step_hz`` after each ``calm_s`` without one."""

    max_rate_hz: float
    min_rate_hz: float = 2.0
    cost_share: float = 0.25  # of a frame's interval, at most, spent handing it over
    drain_slow_s: float = 0.25  # a live-stream flush slower than this: the server is behind
    lagging_s: float = 1.0  # a flush slower than this: the picture is late, say so on it
    calm_s: float = 2.0
    step_hz: float = 2.0

    def __post_init__(self) -> None:
        self.min_rate_hz = min(self.min_rate_hz, self.max_rate_hz)
        self.rate_hz = self.max_rate_hz
        self.next_s = 0.0
        self.last_trouble_s = -1e9
        self.last_raise_s = -1e9
        self.drain_s = 0.0  # the last measured flush of the live stream
        self.over_budget = False  # the last live frame cost more than its share of the interval
        self.dropped = 0  # frames not sent live (not due at the current rate)
        self.slowed = 0  # times the rate was halved

    def due(self, now_s: float) -> bool:
        """Whether the frame at ``now_s`` goes live (a frame not due is dropped, not queued)."""
        if self.max_rate_hz <= 0.0:
            return False
        if now_s < self.next_s:
            self.dropped += 1
            return False
        period = 1.0 / self.rate_hz
        nxt = self.next_s + period
        self.next_s = nxt if nxt > now_s else now_s + period
        return True

    def frame_cost(self, now_s: float, cost_s: float) -> None:
        """A live frame took ``cost_s`` to hand over."""
        self.over_budget = cost_s > self.cost_share / self.rate_hz
        if self.over_budget:
            self._trouble(now_s)
        else:
            self._calm(now_s)

    def drained(self, now_s: float, drain_s: float) -> None:
        """The live stream took ``drain_s`` to flush (``timed out``: at least that)."""
        self.drain_s = drain_s
        if drain_s > self.drain_slow_s:
            self._trouble(now_s)

    @property
    def lagging(self) -> bool:
        """The station knows its live picture is late or thin: the drain into the server is slow,
        or the frames cost more than their budget even at the slowest rate. Say it on the picture."""
        return self.drain_s > self.lagging_s or (self.rate_hz <= self.min_rate_hz and self.over_budget)

    def _trouble(self, now_s: float) -> None:
        if now_s - self.last_trouble_s >= 0.5:  # one halving per half second: a burst counts once
            self.rate_hz = max(self.min_rate_hz, 0.5 * self.rate_hz)
            self.slowed += 1
            self.last_trouble_s = now_s

    def _calm(self, now_s: float) -> None:
        if now_s - self.last_trouble_s >= self.calm_s and now_s - self.last_raise_s >= self.calm_s \
                and self.rate_hz < self.max_rate_hz and not self.lagging:
            self.rate_hz = min(self.max_rate_hz, self.rate_hz + self.step_hz)
            self.last_raise_s = now_s
