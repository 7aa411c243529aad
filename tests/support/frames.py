"""A pymavlink MAVLink object's file: the bytes of the frames it packed and sent; a vehicle's
side of a link made of it, and the clocks of the time-stamping tests that fly one."""

OFFSET_S = -100.0  # station clock - vehicle clock (the vehicle booted 100 s before the station)
ONE_WAY_S = 0.25


class FrameCapture:
    """The file a pymavlink MAVLink object writes to: the bytes of the last frame(s) sent."""

    def __init__(self):
        self.buf = b""

    def write(self, b) -> None:
        self.buf += bytes(b)


def vehicle(sysid: int = 1):
    """(a vehicle's MAVLink object, its capture): pack a frame with ``frame``."""
    from pymavlink.dialects.v20 import common as mavlink

    cap = FrameCapture()
    return mavlink.MAVLink(cap, srcSystem=sysid, srcComponent=1), cap


def frame(mav, cap: FrameCapture, msg) -> bytes:
    """The bytes of ``msg`` as ``mav`` sends it."""
    cap.buf = b""
    mav.send(msg)
    return cap.buf


class Vehicle:
    """A vehicle's side of the link, no sockets: frames, and a stamped telemetry pair."""

    def __init__(self, sysid: int = 1):
        self.mav, self.cap = vehicle(sysid)

    def frame(self, msg) -> bytes:
        return frame(self.mav, self.cap, msg)

    def pair(self, t_vehicle_s: float) -> list[bytes]:
        """LOCAL_POSITION_NED and HIGHRES_IMU stamped ``t_vehicle_s`` on the vehicle's clock."""
        ms = round(t_vehicle_s * 1e3)
        return [self.frame(self.mav.local_position_ned_encode(ms, 0, 0, 0, 240.0, 0, -10.0)),
                self.frame(self.mav.highres_imu_encode(ms * 1000, 0, 0, -9.80665, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))]
