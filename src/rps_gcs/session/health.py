"""The station's own health in plain words, over the whole flight (pure; times are station seconds).

A station that compensates the link's delay must also know its own: whether it reads telemetry as
it comes, runs its ticks on time, and flies samples that are still recent. Each control tick the
process reports what it sees; this object keeps which conditions hold now (the console, the HUD
and the events say them), how long each held over the flight (summary.json), and says each
entry and exit once. Conditions can hold together (a station that reads late also flies stale
samples); ``flying`` is the time engaged with none of them.

- ``waiting``: not engaged yet (no vehicle, no clock offset, no fresh telemetry, limits unread).
- ``telemetry lost``: silent for longer than the failsafe timeout.
- ``stale telemetry``: the newest sample is older than the age bound, so it is not flown.
- ``link suspect``: the measured link does not add up (rps_gcs.session.link); not flown.
- ``station overloaded``: control ticks or datagram reads ran later than ``late_bound_s``; the
  condition holds ``hold_s`` after the last late one, so a busy machine reads as one episode.
"""

from __future__ import annotations

import math

WAITING, FLYING = "waiting", "flying"
LOST, STALE, SUSPECT, OVERLOADED = "telemetry lost", "stale telemetry", "link suspect", "station overloaded"
ALERTS = (LOST, STALE, SUSPECT, OVERLOADED)
# 5 control periods at 50 Hz: later than this, the age the station attaches to what it reads and
# the instant its command leaves are off by more than the link's own jitter
LATE_BOUND_S = 0.1
HOLD_S = 2.0

Notice = tuple[str, str, str]  # (text, level, key)


class Health:
    def __init__(self, late_bound_s: float = LATE_BOUND_S, hold_s: float = HOLD_S):
        self.late_bound_s, self.hold_s = late_bound_s, hold_s
        self.time_in_s = {name: 0.0 for name in (WAITING, FLYING, *ALERTS)}
        self.episodes = {name: 0 for name in ALERTS}
        self.active: frozenset[str] = frozenset()
        self.worst_late_s = 0.0
        self._late_until_s = -math.inf
        self._last_late_s, self._late_what = 0.0, ""
        self._t_s: float | None = None
        self._engaged = False

    def late(self, now_s: float, late_s: float, what: str) -> None:
        """A control tick or a datagram read ``late_s`` after it was due (``what`` says which)."""
        if not late_s > self.late_bound_s:
            return
        self.worst_late_s = max(self.worst_late_s, late_s)
        self._late_until_s = now_s + self.hold_s
        self._last_late_s, self._late_what = late_s, what

    def update(self, now_s: float, engaged: bool, lost: bool, stale: bool, suspect: str,
               sample_age_s: float = math.nan, age_bound_s: float = math.nan) -> list[Notice]:
        """The conditions at ``now_s`` (each control tick); the notices of the ones that began or ended."""
        if self._t_s is not None:
            dt = max(now_s - self._t_s, 0.0)
            for name in self.active:
                self.time_in_s[name] += dt
            if not self._engaged:
                self.time_in_s[WAITING] += dt
            elif not self.active:
                self.time_in_s[FLYING] += dt
        self._t_s, self._engaged = now_s, engaged
        # lost and stale are the failsafe's, so they count once engaged (before, engagement waits for
        # fresh telemetry: the console's "waiting for" says so)
        now = {name for name, on in ((LOST, lost and engaged), (STALE, stale and engaged and not lost),
                                     (SUSPECT, bool(suspect)),
                                     (OVERLOADED, now_s <= self._late_until_s)) if on}
        notices = []
        for name in sorted(now - self.active):
            self.episodes[name] += 1
            notices.append((self._entry(name, suspect, sample_age_s, age_bound_s), "WARN", f"health-{name}"))
        for name in sorted(self.active - now):
            notices.append((f"{name}: ended", "INFO", f"health-{name}-end"))
        self.active = frozenset(now)
        return notices

    def _entry(self, name: str, suspect: str, age_s: float, bound_s: float) -> str:
        if name == STALE:
            return (f"{name}: the newest sample is {age_s:.2f} s old (bound {bound_s:.2f} s): not flown, "
                    "treated as telemetry loss")
        if name == SUSPECT:
            return f"{name}: {suspect}; the configured delays are flown, engagement waits"
        if name == OVERLOADED:
            return (f"{name}: {self._late_what} ran {self._last_late_s * 1e3:.0f} ms late (bound "
                    f"{self.late_bound_s * 1e3:.0f} ms): the machine is too busy for this station")
        return f"{name}: the failsafe holds"

    def alerts(self) -> tuple[str, ...]:
        """The conditions holding now, in a fixed order (the HUD's and the console's)."""
        return tuple(name for name in ALERTS if name in self.active)

    def as_dict(self) -> dict:
        return {"time_in_status_s": {k: round(v, 3) for k, v in self.time_in_s.items()},
                "episodes": dict(self.episodes), "worst_late_s": self.worst_late_s,
                "late_bound_s": self.late_bound_s}
