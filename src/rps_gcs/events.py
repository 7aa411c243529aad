"""The station's event log, coalesced and capped (pure: the caller passes the time).

A peer can make the station log without bound: 57 000 refused PARAM_SETs in 30 s came back as
57 000 vehicle STATUSTEXTs, 6.8 MiB of summary.json. The same event again within
``repeat_s`` of its first entry is counted on that entry (``repeats``) instead of logged; past
``cap`` entries the oldest after the first ``head`` are dropped (counted), so the log keeps how
the flight began and how it ended."""

from __future__ import annotations


class EventLog:
    def __init__(self, entries: list[dict], cap: int = 1000, head: int = 100, repeat_s: float = 5.0):
        if not 0 < head < cap:
            raise ValueError("head: must lie in (0, cap)")
        self.entries = entries
        self.cap, self.head, self.repeat_s = cap, head, repeat_s
        self.coalesced = 0
        self.dropped = 0
        self._last: dict[str, dict] = {}  # key -> its newest entry

    def add(self, t_s: float, text: str, level: str, key: str | None = None) -> dict | None:
        """Log one event; returns the new entry, or None when it was coalesced into an earlier
        one (then nothing should be printed or displayed either)."""
        key = text if key is None else key
        last = self._last.get(key)
        if last is not None and t_s - last["t_s"] < self.repeat_s:
            last["repeats"] = last.get("repeats", 0) + 1
            self.coalesced += 1
            return None
        entry = {"t_s": round(t_s, 4), "level": level, "text": text}
        if len(self.entries) >= self.cap:
            del self.entries[self.head]
            self.dropped += 1
        self.entries.append(entry)
        self._last[key] = entry
        if len(self._last) > 2 * self.cap:  # keys of old entries cannot coalesce any more
            self._last = {k: e for k, e in self._last.items() if t_s - e["t_s"] < self.repeat_s}
            if len(self._last) > self.cap:  # a flood of distinct texts: coalescing is best effort
                self._last.clear()
        return entry
