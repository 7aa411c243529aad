"""Whether the station may fly now: the words that say in what state the vehicle was found when
the station takes over. What engagement still waits for is read from the tick's snapshot
(``rps_gcs.session.snapshot.StationSnapshot.waiting_for``)."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.mavlink.modes import mode_name
from rps_gcs.mavlink.vehicle import VehicleState
from rps_gcs.station import Telemetry

# HEARTBEAT.system_status of a vehicle in its own failsafe (ArduPilot and PX4 report CRITICAL)
IN_FAILSAFE = (mavlink.MAV_STATE_CRITICAL, mavlink.MAV_STATE_EMERGENCY)


def found(latest: Telemetry | None, vehicle: VehicleState, now_s: float) -> tuple[float, str, bool]:
    """At engagement (or when the adapter takes pitch after a roll-out): the flight-path angle
    the reference and the pilot's command start at (a bumpless take-over: a restarted station
    must not push a climbing vehicle to level), the words saying what state the vehicle was
    found in, and whether that is its own failsafe."""
    gamma = latest.theta_rad if latest is not None else 0.0
    age = now_s - latest.t_meas_s if latest is not None else math.inf
    mode = mode_name(vehicle.autopilot, vehicle.custom_mode)
    failsafe = vehicle.system_status in IN_FAILSAFE or "FAILSAFE" in mode.upper()
    return gamma, (f"found the vehicle in {mode}{' (in its own failsafe)' if failsafe else ''} at γ "
                   f"{math.degrees(gamma):+.1f}°, n_y {latest.n_y_g if latest else float('nan'):.2f} g, sample "
                   f"{age:.2f} s old: the reference starts there"), failsafe
