"""The ``ardupilot`` adapter: ArduPlane in GUIDED mode, SET_ATTITUDE_TARGET as pitch ANGLE.

What ArduPlane does with SET_ATTITUDE_TARGET (ArduPlane/GCS_Mavlink.cpp, handleMessage, case
MAVLINK_MSG_ID_SET_ATTITUDE_TARGET; ArduPlane/mode_guided.cpp, ModeGuided::update):

- only in GUIDED (custom_mode 15, ArduPlane/mode.h); anything else is dropped silently;
- the type_mask is inverted, then ``attitude_mask = inverted & 0b10000111``: roll is taken from
  the quaternion when inverted bit 0 (roll-rate "used") or bit 7 (attitude used) is set, pitch
  for bit 1 or 7, yaw for bit 2 or 7. The body-rate VALUES are never read: the rate bits only
  pick which Euler angles of ``q`` become nav_roll_cd / nav_pitch_cd / the yaw demand;
- throttle is forced from ``thrust`` unless THROTTLE_IGNORE (bit 6) is set (and THR_CRUISE > 1);
- each forced axis lapses 3 s after its last message (GUID_TIMEOUT in newer code) and ArduPlane
  goes back to its own navigation (calc_nav_pitch: TECS altitude hold, L1 loiter);
- pitch is clipped to [PTCH_LIM_MIN_DEG, PTCH_LIM_MAX_DEG] (defaults -25, 20 deg).

So the mask sent is 0xC4 = ATTITUDE_IGNORE | THROTTLE_IGNORE | YAW_RATE_IGNORE: roll and pitch
from ``q`` (wings level, roll 0), yaw not taken (no rudder demand), throttle left to TECS.

n_yc becomes a pitch angle: q = g (n_yc - cos(gamma) cos(phi)) / V is integrated,
theta_cmd <- theta_cmd + q dt, starting from the measured pitch, clamped to the configured pitch
limits and to within ``max_lead_rad`` of the latest measured pitch (anti-windup: the vehicle
cannot be further from the command than that without the station seeing it).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from rps_gcs.adapters.base import VehicleView  # noqa: E402
from rps_gcs.mavlink.carrier import NYC_NAME, n_yc_to_pitch_rate  # noqa: E402

GUIDED = 15  # ArduPlane/mode.h, Mode::Number::GUIDED
LOITER = 12
# type_mask bits (common.xml ATTITUDE_TARGET_TYPEMASK)
TYPE_MASK_ROLL_PITCH_ANGLE = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
                              | mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
                              | mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)  # 0xC4
# ArduPilot's telemetry: no HIGHRES_IMU unless built with it; SCALED_IMU / RAW_IMU in mG
WANTED = (mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
          mavlink.MAVLINK_MSG_ID_VFR_HUD, mavlink.MAVLINK_MSG_ID_SCALED_IMU)


def pitch_quaternion(theta_rad: float) -> list[float]:
    """(w, x, y, z) of roll 0, pitch theta, yaw 0."""
    return [math.cos(0.5 * theta_rad), 0.0, math.sin(0.5 * theta_rad), 0.0]


def ardupilot_taken_axes(type_mask: int) -> tuple[bool, bool, bool]:
    """(roll, pitch, yaw) ArduPlane takes from q for ``type_mask`` (its rule, restated)."""
    att = (type_mask ^ 0xFF) & 0b10000111
    return bool(att & 0b10000001), bool(att & 0b10000010), bool(att & 0b10000100)


@dataclass(frozen=True)
class PitchLimits:
    min_rad: float = math.radians(-25.0)
    max_rad: float = math.radians(20.0)
    max_lead_rad: float = math.radians(15.0)

    def __post_init__(self):
        if not self.min_rad < 0.0 < self.max_rad:
            raise ValueError("pitch limits: need min < 0 < max")
        if self.max_lead_rad <= 0:
            raise ValueError("max_lead_rad: must be > 0")


class ArduPilotAdapter:
    name = "ardupilot"
    holds_on_silence = False
    pairing_tol_s = 0.025  # ArduPilot stamps each message with millis() when it is sent
    wanted = WANTED
    kinematics_msg = "GLOBAL_POSITION_INT"  # the endpoint builds gamma and V from this one
    load_msg = "SCALED_IMU"  # and n_y from this one
    mode_delay_s = 0.0

    def __init__(self, limits: PitchLimits = PitchLimits()):
        self.limits = limits
        self.theta_cmd_rad: float | None = None
        self._t_last_s: float | None = None
        self.clamped = 0  # commands cut by the pitch limits or the lead bound

    def reset(self) -> None:
        self.theta_cmd_rad = None
        self._t_last_s = None

    def pitch_command(self, now_s: float, n_yc_g: float, view: VehicleView) -> float | None:
        """The integrated, bounded pitch angle for this tick; None until a pitch was measured."""
        if view.pitch_rad is None or not math.isfinite(view.pitch_rad):
            return None
        lim = self.limits
        if self.theta_cmd_rad is None:
            theta = view.pitch_rad
        else:
            dt = min(max(now_s - self._t_last_s, 0.0), 0.2)  # a long gap is not integrated
            theta = self.theta_cmd_rad + n_yc_to_pitch_rate(n_yc_g, view.speed_mps, view.gamma_rad,
                                                            view.roll_rad) * dt
        lo = max(lim.min_rad, view.pitch_rad - lim.max_lead_rad)
        hi = min(lim.max_rad, view.pitch_rad + lim.max_lead_rad)
        if not lo <= theta <= hi:
            self.clamped += 1
            theta = min(max(theta, lo), hi)
        self.theta_cmd_rad, self._t_last_s = theta, now_s
        return theta

    def command_frames(self, now_s: float, n_yc_g: float, view: VehicleView) -> list:
        theta = self.pitch_command(now_s, n_yc_g, view)
        if theta is None:
            return []
        t_ms = int(now_s * 1000) & 0xFFFFFFFF
        return [mavlink.MAVLink_set_attitude_target_message(t_ms, view.target_system, view.target_component,
                                                            TYPE_MASK_ROLL_PITCH_ANGLE, pitch_quaternion(theta),
                                                            0.0, 0.0, 0.0, 0.0),
                mavlink.MAVLink_named_value_float_message(t_ms, NYC_NAME.encode(), n_yc_g)]

    def engage_frames(self, view: VehicleView) -> list:
        return [_set_mode(view, GUIDED)]

    def is_engaged_mode(self, custom_mode: int | None) -> bool:
        return custom_mode == GUIDED

    def disengage_frames(self, view: VehicleView, previous_mode: int | None) -> list:
        if previous_mode is None or previous_mode == GUIDED:
            return []  # nothing to go back to: the 3 s timeout hands pitch back to ArduPlane
        return [_set_mode(view, previous_mode)]


def _set_mode(view: VehicleView, custom_mode: int):
    return mavlink.MAVLink_command_long_message(view.target_system, view.target_component,
                                                mavlink.MAV_CMD_DO_SET_MODE, 0,
                                                mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode,
                                                0, 0, 0, 0, 0)
