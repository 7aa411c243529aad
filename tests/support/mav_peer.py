"""The test's side of a MAVLink link to an emulator core (no sockets): packs frames as its own
sysid/compid with a running sequence, and parses what the core sent back."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mv


class MavPeer:
    """A ground station on ``dialect`` (pymavlink's common by default; the development one has
    AVAILABLE_MODES and CURRENT_MODE)."""

    def __init__(self, sysid: int = 255, compid: int = 190, dialect=mv):
        self.mav = dialect.MAVLink(None, sysid, compid)
        self.rx = dialect.MAVLink(None, 0, 0)
        self.rx.robust_parsing = True

    def frame(self, msg) -> bytes:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf

    def parse(self, frames: list[bytes]) -> list:
        return [m for f in frames for m in (self.rx.parse_buffer(f) or [])]
