"""The flight-command intake: one SET_ATTITUDE_TARGET -> the command to fly, or the reason
it is refused. Pure functions of the message and the vehicle state; every check is one a
hostile or broken peer can trip (tests/emu/test_hostile_input.py), so none of them raises.

The rps carrier (body pitch rate -> n_yc, rps_gcs.mavlink.carrier) is here; the ArduPlane
personality's pitch-angle target is in ``ardupilot``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.mavlink.carrier import pitch_rate_to_n_yc
from rps_vehicle_emu.config import CommandLimits
from rps_vehicle_emu.vehicle.model import GAMMA, V


@dataclass(frozen=True)
class CommandVerdict:
    """What to do with one attitude target: fly ``value`` (clamped to the limits when
    ``clamped``), or count it as rejected for ``reject``."""

    value: float = math.nan
    clamped: bool = False
    reject: str | None = None


def addressing_refusal(m, sysid: int, compid: int, gcs_sysid: int) -> str | None:
    """Only our station may command, and only us (component 0 = every component)."""
    if m.get_srcSystem() != gcs_sysid:
        return "wrong_source"
    if m.target_system != sysid or m.target_component not in (0, compid):
        return "wrong_target"
    return None


def clamp(value: float, lo: float, hi: float) -> CommandVerdict:
    if lo <= value <= hi:
        return CommandVerdict(value)
    return CommandVerdict(min(max(value, lo), hi), clamped=True)


def rate_target(m, x, limits: CommandLimits) -> CommandVerdict:
    """The rps carrier: body pitch rate q -> n_yc = (V/g) q + cos(gamma) at the vehicle's
    current V and gamma (``x``), clamped to the structural limits."""
    if m.type_mask & mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE:
        return CommandVerdict(reject="pitch_rate_ignored")
    q = m.body_pitch_rate
    if not math.isfinite(q):
        return CommandVerdict(reject="non_finite")
    if not (math.isfinite(x[V]) and x[V] > 1.0 and math.isfinite(x[GAMMA])):
        return CommandVerdict(reject="vehicle_state")
    return clamp(pitch_rate_to_n_yc(q, x[V], x[GAMMA]), limits.n_yc_min_g, limits.n_yc_max_g)


def whole_param(value: float, lo: int, hi: int) -> int | None:
    """A COMMAND_LONG/INT float parameter that must hold a whole number in [lo, hi] (a mode, a
    flag set), or None: NaN, inf, 1e30 or 2.5 from the wire is a refusal, never int()'s error."""
    if not math.isfinite(value) or not lo <= value <= hi or value != int(value):
        return None
    return int(value)
