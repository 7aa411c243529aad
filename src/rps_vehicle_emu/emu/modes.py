"""Mode tables of both personalities, in one place: the rps failsafe state machine and
ArduPlane's mode numbers. Pure data; imported by the personalities and by the config loader.

The rps personality's HEARTBEAT.custom_mode and the failsafe: docs/protocol.md.
"""

from __future__ import annotations

import enum

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.mavlink.modes import PLANE_MODES  # ArduPlane/mode.h, Mode::Number (the station names them too)
from rps_gcs.mavlink.modes import RPS_MODES  # the numbers, in the one table the station reads them by

_NUMBER = {name: number for number, name in RPS_MODES.items()}


class Mode(enum.IntEnum):
    """HEARTBEAT.custom_mode (why these numbers: rps_gcs.mavlink.modes). HOLD and FAILSAFE fly
    the same law (CAS holds n_yc = 1 g)."""

    HOLD = _NUMBER["HOLD"]  # boot: no command received yet
    REMOTE = _NUMBER["REMOTE"]  # following the ground station's n_yc (SET_ATTITUDE_TARGET body pitch rate)
    FAILSAFE = _NUMBER["FAILSAFE"]  # commands stopped for longer than the failsafe timeout


class FsEvent(enum.Enum):
    COMMAND = "valid command"
    TIMEOUT = "command timeout"


# The failsafe state machine, in one place: {state: {event: next_state}}; pairs not listed
# leave the state unchanged.
FAILSAFE_TRANSITIONS: dict[Mode, dict[FsEvent, Mode]] = {
    Mode.HOLD: {FsEvent.COMMAND: Mode.REMOTE},
    Mode.REMOTE: {FsEvent.COMMAND: Mode.REMOTE, FsEvent.TIMEOUT: Mode.FAILSAFE},
    Mode.FAILSAFE: {FsEvent.COMMAND: Mode.REMOTE},
}

SYSTEM_STATUS = {Mode.HOLD: mavlink.MAV_STATE_STANDBY, Mode.REMOTE: mavlink.MAV_STATE_ACTIVE,
                 Mode.FAILSAFE: mavlink.MAV_STATE_CRITICAL}
BASE_MODE = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
             | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

GUIDED = 15
FIXED_WING_MODES = {m for m in PLANE_MODES if not PLANE_MODES[m].startswith("Q") and m != 16}
MANUAL_FLAG_MODES = {0, 3, 4}  # GCS_MAVLINK_Plane::base_mode(): MANUAL_INPUT_ENABLED
GUIDED_FLAG_MODES = {10, 11, 12, 14, 15, 1, 13}  # base_mode(): GUIDED_ENABLED | STABILIZE_ENABLED


def next_mode(mode: Mode, event: FsEvent) -> Mode:
    """The failsafe state after ``event`` (FAILSAFE_TRANSITIONS; unlisted pairs stay)."""
    return FAILSAFE_TRANSITIONS[mode].get(event, mode)


def plane_base_mode(mode: int) -> int:
    """HEARTBEAT.base_mode as GCS_MAVLINK_Plane::base_mode() builds it for ArduPlane ``mode``."""
    base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    if mode in MANUAL_FLAG_MODES:
        return base | mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if mode in GUIDED_FLAG_MODES:
        return base | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
    return base | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
