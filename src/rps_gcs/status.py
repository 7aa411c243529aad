"""The live status of a run: what the console shows once a second. A leaf (it imports nothing
of rps_gcs): the process makes it from the tick's snapshot (rps_gcs.session.snapshot), the
console and the outputs only read it."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Status:
    t_s: float
    heard: bool  # a vehicle has been heard
    phase: str  # the engagement: WAITING, FLYING, IN_MODE, OVERRIDDEN, ABORTED
    mode: str  # the vehicle's mode by name
    rtt_s: float  # measured round trip (NaN before TIMESYNC)
    loss: float  # telemetry loss over the loss window (NaN until it is full)
    gamma_rad: float  # the newest telemetry γ (NaN before any)
    gamma_ref_rad: float  # the pilot's reference (NaN before engagement)
    n_yc_g: float  # the last command, total g
    lambda_hat: float
    failsafe: bool
    alerts: tuple[str, ...] = ()  # rps_gcs.session.health: stale telemetry, link suspect, station overloaded ...
    waiting_for: str = ""  # what engagement waits for, while it waits
    sample_age_s: float = math.nan  # the newest sample's age on the vehicle's clock
