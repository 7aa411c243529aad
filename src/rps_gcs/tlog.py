"""A standard MAVLink telemetry log: each record is an 8-byte big-endian UNIX time in µs
followed by the raw frame (what pymavlink's mavlogdump.py and MAVExplorer read).

One file per run: an existing gcs.tlog is replaced (it used to be appended to, so a reused
--out mixed two runs in one log), never through a symlink. Written unbuffered, one batch per write, so a crash leaves
everything written so far readable. A write that fails (a full disk) raises OSError to the
caller once; after it the log is closed and later batches are counted in ``dropped``, never
retried: a half-written record would misalign every record after it."""

from __future__ import annotations

import struct
from pathlib import Path

from rps_gcs.safe_files import open_binary

_TS = struct.Struct(">Q")


class TlogWriter:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open_binary(self.path)  # never through a planted symlink (issue 28)
        self.records = 0
        self.dropped = 0  # frames not written after a write failed
        self.failed: OSError | None = None

    def write(self, unix_s: float, frames: list[bytes]) -> None:
        if not frames:
            return
        if self._f.closed:
            self.dropped += len(frames)
            return
        stamp = _TS.pack(int(unix_s * 1e6))
        try:
            self._f.write(b"".join(stamp + fr for fr in frames))
        except OSError as exc:
            self.failed = exc
            self.dropped += len(frames)
            self._close_quietly()
            raise
        self.records += len(frames)

    def _close_quietly(self) -> None:
        try:
            self._f.close()
        except OSError:
            pass

    def close(self) -> None:
        if not self._f.closed:
            self._close_quietly()
