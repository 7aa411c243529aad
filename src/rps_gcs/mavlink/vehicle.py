"""What the followed vehicle last said about itself, apart from the samples the station flies:
its HEARTBEAT (autopilot, mode, state), attitude, air data and local position. A frozen value
folded from the endpoint's events (``observe``, pure), so the endpoint stays a codec and every
reader (the adapters' view, the HUD, the status line) gets one consistent picture."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from rps_gcs.mavlink.endpoint import AirData, Attitude, Position, Retargeted, VehicleHeartbeat


@dataclass(frozen=True)
class VehicleState:
    autopilot: int | None = None  # the followed system's HEARTBEAT
    custom_mode: int | None = None
    system_status: int | None = None
    pitch_rad: float | None = None  # None until ATTITUDE
    roll_rad: float = 0.0
    yaw_rad: float = 0.0
    airspeed_mps: float | None = None  # VFR_HUD; None until then, or below 1 m/s
    altitude_m: float | None = None  # VFR_HUD.alt (MSL for ArduPilot and PX4)
    position_ned_m: tuple[float, float, float] | None = None  # LOCAL_POSITION_NED


def observe(state: VehicleState, ev) -> VehicleState:
    """``state`` after the endpoint's event ``ev`` (unchanged by any other event)."""
    if isinstance(ev, Attitude):
        return dataclasses.replace(state, pitch_rad=ev.pitch_rad, roll_rad=ev.roll_rad,
                                   yaw_rad=state.yaw_rad if ev.yaw_rad is None else ev.yaw_rad)
    if isinstance(ev, AirData):
        return dataclasses.replace(state, airspeed_mps=ev.airspeed_mps,
                                   altitude_m=state.altitude_m if ev.altitude_m is None else ev.altitude_m)
    if isinstance(ev, Position):
        return dataclasses.replace(state, position_ned_m=ev.ned_m)
    if isinstance(ev, VehicleHeartbeat):
        return dataclasses.replace(state, autopilot=ev.autopilot, custom_mode=ev.custom_mode,
                                   system_status=ev.system_status)
    if isinstance(ev, Retargeted):  # another vehicle: its mode is not known until it says
        return dataclasses.replace(state, autopilot=None, custom_mode=None, system_status=None)
    return state


def observe_all(state: VehicleState, events) -> VehicleState:
    for ev in events:
        state = observe(state, ev)
    return state
