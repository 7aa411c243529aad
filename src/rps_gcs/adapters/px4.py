"""The ``px4`` adapter: PX4 fixed-wing OFFBOARD, body rates + thrust.

PX4 (src/modules/mavlink/mavlink_receiver.cpp, handle_message_set_attitude_target; docs
flight_modes/offboard.md): setpoints must stream at > 2 Hz for more than 1 s before OFFBOARD
is accepted and while in it (loss: COM_OF_LOSS_T, then COM_OBL_RC_ACT); the body-rate path is
taken when the roll-rate and pitch-rate ignore bits are clear; for fixed-wing ``thrust`` goes
to thrust_body[0]. OFFBOARD is PX4 main mode 6 (px4_custom_mode.h); HEARTBEAT.custom_mode
carries main_mode in bits 16-23 and sub_mode in bits 24-31.

The mask sent is ATTITUDE_IGNORE only (0x80): roll rate, pitch rate, yaw rate and thrust are
demands. Pitch rate carries n_yc (rps_gcs.mavlink.carrier); roll rate = -k_phi * phi keeps the
wings level; yaw rate 0; thrust constant (no speed loop here: PX4's TECS is bypassed in rate
offboard, so pick the cruise thrust). n_y from HIGHRES_IMU (m/s^2).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from rps_gcs.adapters.base import VehicleView  # noqa: E402
from rps_gcs.mavlink.carrier import NYC_NAME, n_yc_to_pitch_rate  # noqa: E402

MAIN_MODE_AUTO, MAIN_MODE_OFFBOARD = 4, 6
SUB_MODE_AUTO_LOITER = 3
TYPE_MASK_RATES_THRUST = mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE  # 0x80
WANTED = (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mavlink.MAVLINK_MSG_ID_HIGHRES_IMU,
          mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_VFR_HUD)


def main_mode(custom_mode: int | None) -> int | None:
    return None if custom_mode is None else (custom_mode >> 16) & 0xFF


@dataclass(frozen=True)
class Px4Settings:
    thrust: float = 0.6  # 0..1
    roll_gain_per_s: float = 1.0  # roll-rate demand per rad of bank

    def __post_init__(self):
        if not 0.0 <= self.thrust <= 1.0:
            raise ValueError("thrust: must lie in [0, 1]")
        if not 0.0 <= self.roll_gain_per_s <= 10.0:
            raise ValueError("roll_gain_per_s: must lie in [0, 10]")


class Px4Adapter:
    name = "px4"
    holds_on_silence = False
    pairing_tol_s = 0.01
    wanted = WANTED
    kinematics_msg = "LOCAL_POSITION_NED"  # the endpoint builds gamma and V from this one
    load_msg = "HIGHRES_IMU"  # and n_y from this one
    mode_delay_s = 1.5  # > 1 s of setpoints before OFFBOARD is accepted

    def __init__(self, settings: Px4Settings = Px4Settings()):
        self.settings = settings

    def reset(self) -> None:
        pass

    def command_frames(self, now_s: float, n_yc_g: float, view: VehicleView) -> list:
        """The setpoint for this tick; none (PX4's offboard-loss timer runs) when an input is
        not finite: PX4 would take a NaN rate as a demand."""
        roll = view.roll_rad if view.roll_rad is not None and math.isfinite(view.roll_rad) else 0.0
        if not (math.isfinite(n_yc_g) and math.isfinite(view.gamma_rad) and math.isfinite(view.speed_mps)
                and view.speed_mps > 0):
            return []
        q = n_yc_to_pitch_rate(n_yc_g, view.speed_mps, view.gamma_rad, roll)
        p = -self.settings.roll_gain_per_s * roll
        t_ms = int(now_s * 1000) & 0xFFFFFFFF
        return [mavlink.MAVLink_set_attitude_target_message(t_ms, view.target_system, view.target_component,
                                                            TYPE_MASK_RATES_THRUST, [1.0, 0.0, 0.0, 0.0],
                                                            p, q, 0.0, self.settings.thrust),
                mavlink.MAVLink_named_value_float_message(t_ms, NYC_NAME.encode(), n_yc_g)]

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
