"""The ``ardupilot`` adapter: ArduPlane in GUIDED mode, SET_ATTITUDE_TARGET as pitch ANGLE + thrust.

What ArduPlane does with SET_ATTITUDE_TARGET (ArduPlane/GCS_Mavlink.cpp,
handle_set_attitude_target; ArduPlane/mode_guided.cpp, ModeGuided::update), read in the
V4.6.0-dev source this project flies in SITL:

- only in GUIDED (custom_mode 15, ArduPlane/mode.h); anything else is dropped silently;
- the type_mask is inverted, then ``attitude_mask = inverted & 0b10000111``: roll is taken from
  the quaternion when inverted bit 0 (roll-rate "used") or bit 7 (attitude used) is set, pitch
  for bit 1 or 7, yaw for bit 2 or 7. The body-rate VALUES are never read: the rate bits only
  pick which Euler angles of ``q`` become nav_roll_cd / nav_pitch_cd / the yaw demand;
- throttle is taken from ``thrust`` (0..1 -> 0..100 %) when THROTTLE_IGNORE (bit 6) is clear and
  TRIM_THROTTLE > 1; otherwise TECS keeps it;
- each forced axis lapses 3 s after its last message and ArduPlane goes back to its own
  navigation (calc_nav_pitch: TECS altitude hold, L1 loiter; calc_throttle);
- pitch is clipped to [PTCH_LIM_MIN_DEG, PTCH_LIM_MAX_DEG] (-20/+25 in SITL's plane.parm).

Throttle: with ``speed_hold`` (the default, ``adapter.throttle = "station"``) the mask is 0x84 =
ATTITUDE_IGNORE | YAW_RATE_IGNORE: roll and pitch from ``q``, thrust from the station's airspeed
hold (rps_gcs.control.speed_hold). Left to TECS (0xC4, ``throttle = "autopilot"``), TECS holds the
guided waypoint's altitude and cuts power when the station climbs (docs/real-autopilot.md).

Engaging out of a turn (a LOITER's 30 deg of bank): the adapter first sends roll only (wings level;
pitch and throttle stay ArduPlane's, TECS holding the height through the roll-out) and takes pitch
once the measured bank has been within ROLL_OUT_LEVEL_RAD for ROLL_OUT_HOLD_S. Taking pitch at the
banked pitch attitude and rolling out at once climbed 0.02-0.03 rad un-commanded on SITL: the
turn's pitch is not the wings-level trim, and the roll-out happens within one round trip, before
the station can see it. ``flying_pitch`` says which phase it is in (the station holds level 1 g
before, and its reference starts at the flight-path angle found when pitch is taken).

n_yc becomes a pitch angle: q = g (n_yc - cos(gamma) cos(phi)) / V is integrated,
theta_cmd <- theta_cmd + q dt, starting from the measured pitch, clamped to the pitch limits
(the station's, intersected with the autopilot's own PTCH_LIM_*_DEG once read) and to within
``max_lead_rad`` of the latest measured pitch (anti-windup).

Safety: the limits are read from the autopilot (``params_wanted``; the process refuses to engage
without them); below ``stall_guard_mps`` (AIRSPEED_MIN + a margin) the adapter stops following
the station — wings level, nose down, full thrust — until the airspeed is back above the guard
plus a hysteresis (``protecting`` says so; the process makes it a loud event). A non-finite
value (pitch, roll, flight-path angle, airspeed, n_yc) never reaches the wire.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.adapters.base import VehicleView
from rps_gcs.adapters.envelope import Envelope, PitchLimits
from rps_gcs.adapters.pitch_angle import PitchIntegrator, pitch_quaternion
from rps_gcs.control.speed_hold import SpeedHoldParams
from rps_gcs.mavlink.carrier import NYC_NAME
from rps_gcs.mavlink.finite import finite as _finite

GUIDED = 15  # ArduPlane/mode.h, Mode::Number::GUIDED
LOITER = 12
# type_mask bits (common.xml ATTITUDE_TARGET_TYPEMASK)
TYPE_MASK_ROLL_PITCH_ANGLE = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
                              | mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
                              | mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)  # 0xC4
TYPE_MASK_ROLL_ONLY = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                       | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
                       | mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
                       | mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)  # 0xC6
TYPE_MASK_ROLL_PITCH_THRUST = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
                               | mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)  # 0x84
# ArduPilot's telemetry: no HIGHRES_IMU unless built with it; SCALED_IMU / RAW_IMU in mG
WANTED = (mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
          mavlink.MAVLINK_MSG_ID_VFR_HUD, mavlink.MAVLINK_MSG_ID_SCALED_IMU)
# The parameters read before engaging, in rps_gcs.adapters.envelope's keys and units: (name in
# V4.5+, scale), (older name, scale). ArduPlane renamed LIM_PITCH_MAX [cdeg] -> PTCH_LIM_MAX_DEG [deg] etc.
PARAMS = {
    "pitch_max_deg": (("PTCH_LIM_MAX_DEG", 1.0), ("LIM_PITCH_MAX", 0.01)),
    "pitch_min_deg": (("PTCH_LIM_MIN_DEG", 1.0), ("LIM_PITCH_MIN", 0.01)),
    "roll_limit_deg": (("ROLL_LIMIT_DEG", 1.0), ("LIM_ROLL_CD", 0.01)),
    "airspeed_min_mps": (("AIRSPEED_MIN", 1.0), ("ARSPD_FBW_MIN", 1.0)),
    "airspeed_trim_mps": (("AIRSPEED_CRUISE", 1.0), ("TRIM_ARSPD_CM", 0.01)),
    "trim_thrust": (("TRIM_THROTTLE", 0.01),),  # %
    "thrust_max": (("THR_MAX", 0.01),),  # %
}
STALL_HYSTERESIS_MPS = 3.0
ROLL_OUT_LEVEL_RAD = math.radians(3.0)
ROLL_OUT_HOLD_S = 0.5
RECOVERY_PITCH_RAD = math.radians(-5.0)


def ardupilot_taken_axes(type_mask: int) -> tuple[bool, bool, bool]:
    """(roll, pitch, yaw) ArduPlane takes from q for ``type_mask`` (its rule, restated)."""
    att = (type_mask ^ 0xFF) & 0b10000111
    return bool(att & 0b10000001), bool(att & 0b10000010), bool(att & 0b10000100)


class ArduPilotAdapter(Envelope):
    name = "ardupilot"
    pairing_tol_s = 0.025  # ArduPilot stamps each message with millis() when it is sent
    wanted = WANTED
    kinematics_msg = "GLOBAL_POSITION_INT"
    load_msg = "SCALED_IMU"

    def __init__(self, limits: PitchLimits = PitchLimits(), speed_hold: SpeedHoldParams | None = None,
                 stall_margin_mps: float = 2.0, require_params: bool = False, trim_from_autopilot: bool = False):
        # trim_from_autopilot: V_trim and the trim thrust from AIRSPEED_CRUISE, TRIM_THROTTLE
        super().__init__(PARAMS, limits, speed_hold, stall_margin_mps, STALL_HYSTERESIS_MPS, require_params,
                         trim_from_autopilot)
        self.pitch = PitchIntegrator()  # n_yc -> the pitch angle sent
        self.thrust: float | None = None
        self.flying_pitch = False  # until the roll-out after engaging is over
        self._level_since_s: float | None = None
        self._taken_notice = False

    # ---- commands -----------------------------------------------------------------------
    def reset(self) -> None:
        self.pitch.reset()
        self.flying_pitch, self._level_since_s = False, None  # a resumed stream rolls out again
        if self.speed_hold is not None:
            self.speed_hold.reset()

    def pitch_command(self, now_s: float, n_yc_g: float, view: VehicleView) -> float | None:
        """The integrated, bounded pitch angle for this tick (rps_gcs.adapters.pitch_angle)."""
        return self.pitch.step(now_s, n_yc_g, view, self.limits, RECOVERY_PITCH_RAD if self.protecting else None)

    @property
    def theta_cmd_rad(self) -> float | None:
        return self.pitch.theta_cmd_rad

    @property
    def clamped(self) -> int:
        return self.pitch.clamped

    @property
    def rejected_nonfinite(self) -> int:
        return self.pitch.rejected_nonfinite

    def pitch_taken_now(self) -> bool:
        taken, self._taken_notice = self._taken_notice, False
        return taken

    def _rolling_out(self, now_s: float, view: VehicleView) -> bool:
        """Still rolling out (pitch left to ArduPlane)? Ends once the measured bank has been
        level for ROLL_OUT_HOLD_S; the stall recovery ends it at once (it flies pitch)."""
        if self.flying_pitch:
            return False
        if not self.protecting:
            if not (_finite(view.roll_rad) and abs(view.roll_rad) <= ROLL_OUT_LEVEL_RAD):
                self._level_since_s = None
                return True
            self._level_since_s = now_s if self._level_since_s is None else self._level_since_s
            if now_s - self._level_since_s < ROLL_OUT_HOLD_S:
                return True
        self.flying_pitch = self._taken_notice = True
        return False

    def command_frames(self, now_s: float, n_yc_g: float, view: VehicleView) -> list:
        self.check_stall(view.airspeed_mps)
        t_ms = int(now_s * 1000) & 0xFFFFFFFF
        if self._rolling_out(now_s, view):  # wings level, ArduPlane's own pitch and throttle
            return [mavlink.MAVLink_set_attitude_target_message(t_ms, view.target_system, view.target_component,
                                                                TYPE_MASK_ROLL_ONLY, pitch_quaternion(0.0),
                                                                0.0, 0.0, 0.0, 0.0),
                    mavlink.MAVLink_named_value_float_message(t_ms, NYC_NAME.encode(), 1.0)]
        theta = self.pitch_command(now_s, n_yc_g, view)
        if theta is None:
            return []
        mask, thrust = TYPE_MASK_ROLL_PITCH_ANGLE, 0.0
        if self.speed_hold is not None:
            mask = TYPE_MASK_ROLL_PITCH_THRUST
            thrust = (self.speed_hold.p.thrust_max if self.protecting
                      else self.speed_hold.update(now_s, view.airspeed_mps, view.gamma_rad))
            self.thrust = thrust
        return [mavlink.MAVLink_set_attitude_target_message(t_ms, view.target_system, view.target_component,
                                                            mask, pitch_quaternion(theta), 0.0, 0.0, 0.0, thrust),
                mavlink.MAVLink_named_value_float_message(t_ms, NYC_NAME.encode(),
                                                          n_yc_g if _finite(n_yc_g) else 1.0)]

    # ---- modes --------------------------------------------------------------------------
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
