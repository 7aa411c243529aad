"""A live stick: MAVLink MANUAL_CONTROL (from QGroundControl's or MAVProxy's joystick) as the
pilot's flight-path-angle command. Pure: bytes in, the newest command out.

MANUAL_CONTROL.x is pitch in [-1000, 1000], forward (nose down) positive, as in
common.xml; stick back (x < 0) commands a climb: theta_c = -x/1000 * full_scale.
"""

from __future__ import annotations


from pymavlink.dialects.v20 import common as mavlink


def stick_to_theta_c(x: int, full_scale_rad: float) -> float:
    x = max(-1000, min(1000, int(x)))
    return -x / 1000.0 * full_scale_rad


class ManualControlInput:
    def __init__(self, full_scale_rad: float):
        self.full_scale_rad = full_scale_rad
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.theta_c_rad: float | None = None
        self.t_last_s: float | None = None
        self.received = 0
        self.bad = 0

    def receive(self, now_s: float, data: bytes) -> float | None:
        try:
            msgs = self.parser.parse_buffer(data) or []
        except Exception:
            self.bad += 1
            self.parser.buf = bytearray()
            self.parser.buf_index = 0
            return self.theta_c_rad
        for m in msgs:
            if m.get_type() == "MANUAL_CONTROL":
                self.theta_c_rad = stick_to_theta_c(m.x, self.full_scale_rad)
                self.t_last_s = now_s
                self.received += 1
            elif m.get_type() == "BAD_DATA":
                self.bad += 1
        return self.theta_c_rad
