"""How a normal-load command n_yc rides in a standard MAVLink message (docs/protocol.md).

No MAVLink message carries a load factor. rps sends SET_ATTITUDE_TARGET with a body pitch
rate (PX4 offboard semantics: body rates + thrust, attitude ignored), related to the load
factor by the point-mass kinematics of a wings-level or banked turn with alpha-dot ~ 0:

    q = g * (n_yc - cos(gamma) * cos(phi)) / V        n_yc = cos(gamma) * cos(phi) + q * V / g

The sender evaluates (V, gamma, phi) with its best estimate of the vehicle at the instant the
command will act (the station: its prediction); the receiver with its own state at arrival.
The exact n_yc also goes in NAMED_VALUE_FLOAT "NYC" for logs; receivers must not need it.
"""

from __future__ import annotations

import math
from rps_gcs.constants import G_MPS2


# SET_ATTITUDE_TARGET.type_mask: ignore roll rate (1), yaw rate (4), throttle (64), attitude (128):
# only the body pitch rate is a demand.
TYPE_MASK_PITCH_RATE_ONLY = 1 | 4 | 64 | 128
NYC_NAME = "NYC"


def n_yc_to_pitch_rate(n_yc_g: float, V_mps: float, gamma_rad: float, roll_rad: float = 0.0) -> float:
    if V_mps <= 0:
        raise ValueError(f"V_mps must be > 0, got {V_mps}")
    return G_MPS2 * (n_yc_g - math.cos(gamma_rad) * math.cos(roll_rad)) / V_mps


def pitch_rate_to_n_yc(q_radps: float, V_mps: float, gamma_rad: float, roll_rad: float = 0.0) -> float:
    if V_mps <= 0:
        raise ValueError(f"V_mps must be > 0, got {V_mps}")
    return math.cos(gamma_rad) * math.cos(roll_rad) + q_radps * V_mps / G_MPS2
