"""A pymavlink MAVLink object's file: the bytes of the frames it packed and sent."""


class FrameCapture:
    """The file a pymavlink MAVLink object writes to: the bytes of the last frame(s) sent."""

    def __init__(self):
        self.buf = b""

    def write(self, b) -> None:
        self.buf += bytes(b)
