"""Whether the station may fly now, read from the process's parts (as rps_gcs.status reads them):
the newest sample's age, the link's verdict and the station's health each control tick, and what
engagement still waits for, in words."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.mavlink.modes import mode_name

# HEARTBEAT.system_status of a vehicle in its own failsafe (ArduPilot and PX4 report CRITICAL)
IN_FAILSAFE = (mavlink.MAV_STATE_CRITICAL, mavlink.MAV_STATE_EMERGENCY)

if TYPE_CHECKING:
    from rps_gcs.process import GcsProcess
    from rps_gcs.station import Station


def sample_age_s(station: Station, now_s: float) -> float:
    """The newest sample's age on the vehicle's clock (inf before any)."""
    latest = station.latest
    return now_s - latest.t_meas_s if latest is not None else math.inf


def watch(proc: GcsProcess, now_s: float) -> None:
    """Each control tick, engaged or not: the link checked, the station's health said."""
    proc.link.assess(now_s, proc.ep.sync)
    ad = proc.handover.adapter
    if ad is not None and ad.pitch_taken_now():  # the roll-out is over: the reference starts here
        found, _ = take_over(proc, now_s)
        proc.event(f"wings level: taking pitch; {found}", "INFO")
    age = sample_age_s(proc.station, now_s)
    stale = proc.station.latest is not None and not age <= proc.age_bound_s
    for text, level, key in proc.health.update(now_s, proc.handover.engagement.engaged, proc.link.failsafe,
                                               stale, proc.link.suspect, age, proc.age_bound_s):
        proc.event(text, level, key)


def waiting_for(proc: GcsProcess, now_s: float) -> str:
    """What engagement still waits for ("" once it may engage): a vehicle that streams (the first
    autopilot that does is followed: rps_gcs.mavlink.endpoint), telemetry at the requested rate,
    the vehicle's clock (TIMESYNC), a consistent link, a fresh newest sample, the autopilot's
    limits and, with the measured horizon, a measured round trip."""
    age = sample_age_s(proc.station, now_s)
    if proc.ep.target_system is None or proc.station.latest is None:
        return "a vehicle's telemetry"
    if not proc.link.flowing(now_s):
        return "telemetry at the requested rate"
    if proc.ep.sync.best(now_s) is None or not proc.intake.latest_synced or not proc.link.estimate.valid:
        # a sample stamped before the offset was known is aged by the configured downlink: unjudged
        return "a TIMESYNC clock offset (the age of every sample is measured against it)"
    if proc.link.suspect:
        return f"a consistent link ({proc.link.suspect})"
    if not age <= proc.age_bound_s:
        return f"fresh telemetry (the newest sample is {age:.2f} s old)"
    if not proc.handover.ready():
        return "the autopilot's limits"
    if proc.cfg.predictor.horizon == "measured" and not proc.link.estimate.valid:
        return "a measured round trip"
    return ""


def take_over(proc: GcsProcess, now_s: float) -> tuple[str, bool]:
    """At engagement: the reference and the pilot's command start at the flight-path angle the
    vehicle is found at (a bumpless take-over: a restarted station must not push a climbing
    vehicle to level), and the words saying what state it was found in."""
    latest, ep = proc.station.latest, proc.ep
    gamma = latest.theta_rad if latest is not None else 0.0
    proc.station.take_over(gamma)
    proc.seat.take_over(gamma, now_s)
    mode = mode_name(ep.vehicle_autopilot, ep.vehicle_custom_mode)
    failsafe = ep.vehicle_state in IN_FAILSAFE or "FAILSAFE" in mode.upper()
    return (f"found the vehicle in {mode}{' (in its own failsafe)' if failsafe else ''} at γ "
            f"{math.degrees(gamma):+.1f}°, n_y {latest.n_y_g if latest else float('nan'):.2f} g, sample "
            f"{sample_age_s(proc.station, now_s):.2f} s old: the reference starts there"), failsafe
