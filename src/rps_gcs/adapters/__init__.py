"""Autopilot adapters: n_yc -> the messages a given autopilot flies (see base.Adapter).

``kind_for_autopilot`` picks one from HEARTBEAT.autopilot; ``make_adapter`` builds it from the
[adapter] config section.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.adapters.ardupilot import ArduPilotAdapter, PitchLimits
from rps_gcs.adapters.base import Adapter, VehicleView
from rps_gcs.adapters.px4 import Px4Adapter, Px4Settings
from rps_gcs.adapters.rps import RpsAdapter

__all__ = ["Adapter", "VehicleView", "kind_for_autopilot", "make_adapter", "RpsAdapter", "ArduPilotAdapter",
           "Px4Adapter"]

BY_AUTOPILOT = {mavlink.MAV_AUTOPILOT_GENERIC: "rps", mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA: "ardupilot",
                mavlink.MAV_AUTOPILOT_PX4: "px4"}


def kind_for_autopilot(autopilot: int) -> str | None:
    """The adapter for HEARTBEAT.autopilot, or None when rps does not know that autopilot."""
    return BY_AUTOPILOT.get(autopilot)


def make_adapter(kind: str, cfg=None) -> Adapter:
    """``cfg``: an rps_gcs.config.gcs.AdapterConfig (defaults when None)."""
    if kind == "rps":
        return RpsAdapter()
    if kind == "ardupilot":
        if cfg is None:
            return ArduPilotAdapter()
        limits = PitchLimits(math.radians(cfg.pitch_min_deg), math.radians(cfg.pitch_max_deg),
                             math.radians(cfg.max_lead_deg))
        hold = cfg.speed_hold if cfg.throttle == "station" else None
        return ArduPilotAdapter(limits, hold, cfg.stall_margin_mps, require_params=cfg.require_autopilot_limits,
                                trim_from_autopilot=cfg.speed_hold_trim == "autopilot")
    if kind == "px4":
        if cfg is None:
            return Px4Adapter()
        limits = PitchLimits(math.radians(cfg.pitch_min_deg), math.radians(cfg.pitch_max_deg),
                             math.radians(cfg.max_lead_deg))
        return Px4Adapter(Px4Settings(
            cfg.px4_thrust, cfg.px4_roll_gain_per_s,
            speed_hold=cfg.speed_hold if cfg.px4_throttle == "station" else None,
            trim_from_autopilot=cfg.speed_hold_trim == "autopilot", limits=limits,
            envelope_gain_per_s=cfg.px4_envelope_gain_per_s, stall_margin_mps=cfg.stall_margin_mps,
            stall_hysteresis_mps=cfg.px4_stall_hysteresis_mps, require_params=cfg.require_autopilot_limits,
            command=cfg.px4_command))
    raise ValueError(f"adapter kind: must be rps, ardupilot or px4, got {kind!r}")
