"""A standard MAVLink telemetry log: each record is an 8-byte big-endian UNIX time in µs
followed by the raw frame (what pymavlink's mavlogdump.py and MAVExplorer read).

Flushed after every record batch so a crash leaves everything written so far readable."""

from __future__ import annotations

import struct
from pathlib import Path

_TS = struct.Struct(">Q")


class TlogWriter:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = self.path.open("ab")
        self.records = 0

    def write(self, unix_s: float, frames: list[bytes]) -> None:
        if not frames or self._f.closed:
            return
        stamp = _TS.pack(int(unix_s * 1e6))
        self._f.write(b"".join(stamp + fr for fr in frames))
        self._f.flush()
        self.records += len(frames)

    def close(self) -> None:
        if not self._f.closed:
            self._f.flush()
            self._f.close()
