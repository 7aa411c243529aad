"""The ``rps`` adapter: the emulator's own protocol (docs/protocol.md).

SET_ATTITUDE_TARGET with only the body pitch rate q = g (n_yc - cos(gamma) cos(phi)) / V as a
demand (rps_gcs.mavlink.carrier), plus NAMED_VALUE_FLOAT "NYC" for logs. The emulator has no
modes to change; it follows the first valid command. On telemetry loss the station keeps
commanding level 1 g (the ground-side failsafe), as it always has.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.adapters.base import AdapterBase, VehicleView
from rps_gcs.mavlink.carrier import NYC_NAME, TYPE_MASK_PITCH_RATE_ONLY, n_yc_to_pitch_rate

WANTED = (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mavlink.MAVLINK_MSG_ID_HIGHRES_IMU,
          mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_VFR_HUD)


def _t_ms(now_s: float) -> int:
    return int(now_s * 1000) & 0xFFFFFFFF


def rps_frames(now_s: float, n_yc_g: float, speed_mps: float, gamma_rad: float, roll_rad: float,
               target_system: int, target_component: int) -> tuple[list, float]:
    q = n_yc_to_pitch_rate(n_yc_g, speed_mps, gamma_rad, roll_rad)
    t_ms = _t_ms(now_s)
    return [mavlink.MAVLink_set_attitude_target_message(t_ms, target_system, target_component,
                                                        TYPE_MASK_PITCH_RATE_ONLY, [1.0, 0.0, 0.0, 0.0],
                                                        0.0, q, 0.0, 0.0),
            mavlink.MAVLink_named_value_float_message(t_ms, NYC_NAME.encode(), n_yc_g)], q


class RpsAdapter(AdapterBase):
    name = "rps"
    holds_on_silence = True  # the emulator's own link: the ground-side 1 g hold
    wanted = WANTED

    def __init__(self):
        self.last_pitch_rate_radps = float("nan")

    def command_frames(self, now_s: float, n_yc_g: float, view: VehicleView) -> list:
        if not (math.isfinite(n_yc_g) and math.isfinite(view.gamma_rad) and math.isfinite(view.speed_mps)
                and view.speed_mps > 0):
            return []  # nothing rather than a NaN rate (the emulator would reject it anyway)
        # the emulator's law is wings level: phi = 0 on both ends of the carrier
        msgs, self.last_pitch_rate_radps = rps_frames(now_s, n_yc_g, view.speed_mps, view.gamma_rad, 0.0,
                                                      view.target_system, view.target_component)
        return msgs
