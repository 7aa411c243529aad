"""The live status of a run (what the console shows once a second), read from the process's
parts as summary.py reads the end of the run."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from rps_gcs.mavlink.modes import mode_name
from rps_gcs.session import readiness

if TYPE_CHECKING:
    from rps_gcs.process import GcsProcess


@dataclass(frozen=True)
class Status:
    t_s: float
    heard: bool  # a vehicle has been heard
    phase: str  # the engagement: WAITING, FLYING, IN_MODE, OVERRIDDEN, ABORTED
    mode: str  # the vehicle's mode by name
    rtt_s: float  # measured round trip (NaN before TIMESYNC)
    loss: float  # telemetry loss over the last second
    gamma_rad: float  # the newest telemetry γ (NaN before any)
    gamma_ref_rad: float  # the pilot's reference (NaN before engagement)
    n_yc_g: float  # the last command, total g
    lambda_hat: float
    failsafe: bool
    alerts: tuple[str, ...] = ()  # rps_gcs.session.health: stale telemetry, link suspect, station overloaded ...
    waiting_for: str = ""  # what engagement waits for, while it waits
    sample_age_s: float = math.nan  # the newest sample's age on the vehicle's clock


def status_of(proc: GcsProcess) -> Status:
    now, nan = proc.now(), math.nan
    latest, last = proc.station.latest, proc.record.last_tick
    est = proc.link.estimate
    return Status(
        t_s=now, heard=proc.ep.target_system is not None, phase=proc.handover.engagement.phase.name,
        mode=mode_name(proc.ep.vehicle_autopilot, proc.ep.vehicle_custom_mode),
        rtt_s=est.rtt_s if est.valid else nan, loss=proc.link.loss(now) if latest is not None else nan,
        gamma_rad=latest.theta_rad if latest is not None else nan,
        gamma_ref_rad=last[2] if last else nan, n_yc_g=last[3] if last else nan,
        lambda_hat=last[4] if last else nan, failsafe=proc.link.failsafe and latest is not None,
        alerts=proc.health.alerts(),
        waiting_for="" if proc.handover.engagement.engaged else readiness.waiting_for(proc, now),
        sample_age_s=readiness.sample_age_s(proc.station, now) if latest is not None else nan)
