"""The ``px4`` adapter: PX4 fixed-wing OFFBOARD, body rates + the station's thrust.

What PX4 does with SET_ATTITUDE_TARGET, read in the source this project flies in SITL
(dakejahl/PX4-Autopilot 2b79738a84dc, tracking upstream main, 2026-05; ../shared/sitl/PX4.md):

- src/modules/mavlink/mavlink_receiver.cpp, handle_message_set_attitude_target: accepted only when
  MAV_FWDEXTSP is set (default 1) and the target system/component match (or are 0). The
  **body-rate path** is taken when both BODY_ROLL_RATE_IGNORE and BODY_PITCH_RATE_IGNORE are
  clear; yaw rate is NaN (not controlled) when YAW_RATE_IGNORE is set. Every such message
  publishes offboard_control_mode{body_rate} (the offboard heartbeat), but the
  vehicle_rates_setpoint is published only while nav_state is OFFBOARD. With THROTTLE_IGNORE
  clear, ``fill_thrust`` puts ``thrust`` into thrust_body[0] for MAV_TYPE_FIXED_WING.
- src/modules/commander/ModeUtil/control_mode.cpp: OFFBOARD with body_rate (and no attitude)
  enables only flag_control_rates + allocation: fw_att_control and TECS are off, nothing holds
  the airspeed but this thrust.
- src/modules/fw_rate_control/FixedwingRateControl.cpp: the rate setpoint goes through the
  airspeed-scaled rate PID (FW_RR_*, FW_PR_*, FW_YR_*); ``thrust_body[0]`` is passed straight
  to the motor ("throttle passed through if it is finite", 0 when NaN).
- OFFBOARD is main mode 6 (px4_custom_mode.h); HEARTBEAT.custom_mode carries main_mode in bits
  16-23 and sub_mode in bits 24-31. > 1 s of setpoints before OFFBOARD is accepted, and their
  loss for COM_OF_LOSS_T (1 s) triggers COM_OBL_RC_ACT.

So the mask sent is ATTITUDE_IGNORE only (0x80): roll, pitch, yaw rate and thrust are demands.

``command = "attitude"`` flies the other path instead: mask 0x07 (the three rate-ignore bits, the
attitude used) publishes a vehicle_attitude_setpoint (only in OFFBOARD), control_mode.cpp then
enables fw_att_control's attitude loop as well, and n_yc becomes a pitch ANGLE exactly as for
ArduPlane (rps_gcs.adapters.pitch_angle: q integrated from the measured pitch, bounded by the
limits and the lead), roll 0 (wings level), thrust from the airspeed hold as for rates.
Pitch rate carries n_yc (rps_gcs.mavlink.carrier, q = g (n_yc - cos(gamma) cos(phi)) / V);
roll rate = -k_phi * phi keeps the wings level; yaw rate 0. Thrust: the station's airspeed hold
(rps_gcs.control.speed_hold, ``speed_hold``), its trim from FW_AIRSPD_TRIM / FW_THR_TRIM when
``trim_from_autopilot``, or a constant (``speed_hold=None``, the old behaviour).

Safety, as the ardupilot adapter: FW_P_LIM_MIN/MAX, FW_R_LIM, FW_AIRSPD_MIN are read before
engaging (``params_wanted``; the process refuses to engage without them when
``require_params``). The pitch envelope is kept on a rate command by bounding q to
k_env (theta_lim - theta) at each limit. Below ``stall_guard_mps`` (FW_AIRSPD_MIN + margin) the
adapter stops following the station: wings level, the nose driven to -5 deg, full thrust, until
the airspeed is ``stall_hysteresis_mps`` above the guard. n_y from HIGHRES_IMU (m/s^2); no
non-finite value reaches the wire.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.adapters.base import VehicleView
from rps_gcs.adapters.envelope import Envelope, PitchLimits
from rps_gcs.adapters.pitch_angle import PitchIntegrator, pitch_quaternion
from rps_gcs.control.speed_hold import SpeedHoldParams
from rps_gcs.mavlink.carrier import NYC_NAME, n_yc_to_pitch_rate
from rps_gcs.mavlink.finite import finite as _finite

MAIN_MODE_AUTO, MAIN_MODE_OFFBOARD = 4, 6
SUB_MODE_AUTO_LOITER = 3
TYPE_MASK_RATES_THRUST = mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE  # 0x80
TYPE_MASK_ATTITUDE_THRUST = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                             | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                             | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)  # 0x07
WANTED = (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mavlink.MAVLINK_MSG_ID_HIGHRES_IMU,
          mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_VFR_HUD)
# PX4 parameters read before engaging (all REAL32 in PX4: PARAM_VALUE carries them as floats)
# (in rps_gcs.adapters.envelope's keys; PX4's units are already those)
PARAMS = {"pitch_max_deg": (("FW_P_LIM_MAX", 1.0),), "pitch_min_deg": (("FW_P_LIM_MIN", 1.0),),
          "roll_limit_deg": (("FW_R_LIM", 1.0),), "airspeed_min_mps": (("FW_AIRSPD_MIN", 1.0),),
          "airspeed_trim_mps": (("FW_AIRSPD_TRIM", 1.0),), "trim_thrust": (("FW_THR_TRIM", 1.0),),
          "thrust_max": (("FW_THR_MAX", 1.0),)}
RECOVERY_PITCH_RAD = math.radians(-5.0)


def main_mode(custom_mode: int | None) -> int | None:
    return None if custom_mode is None else (custom_mode >> 16) & 0xFF


@dataclass(frozen=True)
class Px4Settings:
    thrust: float = 0.6  # 0..1, the constant thrust when there is no speed hold
    roll_gain_per_s: float = 1.0  # roll-rate demand per rad of bank
    speed_hold: SpeedHoldParams | None = None  # None: constant ``thrust``
    trim_from_autopilot: bool = False  # V_trim, trim thrust from FW_AIRSPD_TRIM, FW_THR_TRIM
    limits: PitchLimits = PitchLimits()  # the station's own bounds, intersected with FW_P_LIM_*
    envelope_gain_per_s: float = 2.0  # the largest pitch rate per rad of margin left to a pitch limit
    stall_margin_mps: float = 2.0
    stall_hysteresis_mps: float = 1.5
    require_params: bool = False
    command: str = "rates"  # "rates" (body rates, mask 0x80) or "attitude" (a pitch angle, mask 0x07)

    def __post_init__(self):
        if self.command not in ("rates", "attitude"):
            raise ValueError("command: must be rates or attitude")
        if not 0.0 <= self.thrust <= 1.0:
            raise ValueError("thrust: must lie in [0, 1]")
        if not 0.0 <= self.roll_gain_per_s <= 10.0:
            raise ValueError("roll_gain_per_s: must lie in [0, 10]")
        if not 0.1 <= self.envelope_gain_per_s <= 20.0:
            raise ValueError("envelope_gain_per_s: must lie in [0.1, 20]")
        if not 0.0 <= self.stall_margin_mps <= 50.0 or not 0.0 <= self.stall_hysteresis_mps <= 20.0:
            raise ValueError("stall margin / hysteresis: must lie in [0, 50] / [0, 20] m/s")


class Px4Adapter(Envelope):
    name = "px4"
    pairing_tol_s = 0.01
    wanted = WANTED
    mode_delay_s = 1.5  # > 1 s of setpoints before OFFBOARD is accepted

    def __init__(self, settings: Px4Settings = Px4Settings()):
        super().__init__(PARAMS, settings.limits, settings.speed_hold, settings.stall_margin_mps,
                         settings.stall_hysteresis_mps, settings.require_params, settings.trim_from_autopilot)
        self.settings = settings
        self.thrust: float | None = None
        self._rate_clamped = 0  # pitch-rate commands cut by the pitch envelope
        self._rejected = 0  # ticks with a non-finite input, counted here (the integrator counts its own)
        self.pitch = PitchIntegrator()  # command = "attitude": n_yc -> the pitch angle sent

    # ---- commands -----------------------------------------------------------------------
    def reset(self) -> None:
        self.pitch.reset()
        if self.speed_hold is not None:
            self.speed_hold.reset()

    @property
    def theta_cmd_rad(self) -> float | None:
        return self.pitch.theta_cmd_rad if self.settings.command == "attitude" else None

    @property
    def clamped(self) -> int:
        """Commands cut by the pitch envelope: rates bounded near a limit, or angles clamped."""
        return self._rate_clamped + self.pitch.clamped

    @property
    def rejected_nonfinite(self) -> int:
        return self._rejected + self.pitch.rejected_nonfinite

    def pitch_rate(self, n_yc_g: float, view: VehicleView, roll: float) -> float:
        """n_yc as a body pitch rate, kept inside the pitch envelope (or the stall recovery)."""
        k = self.settings.envelope_gain_per_s
        theta = view.pitch_rad if _finite(view.pitch_rad) else None
        if self.protecting:
            return 0.0 if theta is None else k * (max(RECOVERY_PITCH_RAD, self.limits.min_rad) - theta)
        q = n_yc_to_pitch_rate(n_yc_g, view.speed_mps, view.gamma_rad, roll)
        if theta is not None:
            lo, hi = k * (self.limits.min_rad - theta), k * (self.limits.max_rad - theta)
            if not lo <= q <= hi:
                self._rate_clamped += 1
                q = min(max(q, lo), hi)
        return q

    def command_frames(self, now_s: float, n_yc_g: float, view: VehicleView) -> list:
        """The setpoint for this tick; none (PX4's offboard-loss timer runs) when an input is
        not finite: PX4 would take a NaN rate as a demand."""
        roll = view.roll_rad if _finite(view.roll_rad) else 0.0
        if not (_finite(n_yc_g, view.gamma_rad, view.speed_mps) and view.speed_mps > 0):
            self._rejected += 1
            return []
        self.check_stall(view.airspeed_mps)
        t_ms = int(now_s * 1000) & 0xFFFFFFFF
        if self.settings.command == "attitude":
            theta = self.pitch.step(now_s, n_yc_g, view, self.limits, RECOVERY_PITCH_RAD if self.protecting else None)
            if theta is None:  # counted by the integrator when a pitch was measured, as for ArduPlane
                return []
            mask, quat, p, q = TYPE_MASK_ATTITUDE_THRUST, pitch_quaternion(theta), 0.0, 0.0
        else:
            mask, quat = TYPE_MASK_RATES_THRUST, [1.0, 0.0, 0.0, 0.0]
            q, p = self.pitch_rate(n_yc_g, view, roll), -self.settings.roll_gain_per_s * roll
        self.thrust = self._thrust(now_s, view)
        return [mavlink.MAVLink_set_attitude_target_message(t_ms, view.target_system, view.target_component,
                                                            mask, quat, p, q, 0.0, self.thrust),
                mavlink.MAVLink_named_value_float_message(t_ms, NYC_NAME.encode(), n_yc_g)]

    def _thrust(self, now_s: float, view: VehicleView) -> float:
        if self.speed_hold is None:
            return self.settings.thrust
        if self.protecting:
            return self.speed_hold.p.thrust_max
        return self.speed_hold.update(now_s, view.airspeed_mps, view.gamma_rad)

    # ---- modes --------------------------------------------------------------------------
    def engage_frames(self, view: VehicleView) -> list:
        return [_set_mode(view, MAIN_MODE_OFFBOARD, 0)]

    def is_engaged_mode(self, custom_mode: int | None) -> bool:
        return main_mode(custom_mode) == MAIN_MODE_OFFBOARD

    def disengage_frames(self, view: VehicleView, previous_mode: int | None) -> list:
        if previous_mode is None or self.is_engaged_mode(previous_mode):
            # no mode to go back to: AUTO.LOITER rather than leave PX4 to its offboard-loss action
            return [_set_mode(view, MAIN_MODE_AUTO, SUB_MODE_AUTO_LOITER)]
        return [_set_mode(view, main_mode(previous_mode), (previous_mode >> 24) & 0xFF)]


def _set_mode(view: VehicleView, main: int, sub: int):
    return mavlink.MAVLink_command_long_message(view.target_system, view.target_component,
                                                mavlink.MAV_CMD_DO_SET_MODE, 0,
                                                mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub,
                                                0, 0, 0, 0)
