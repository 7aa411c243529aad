"""The station at one instant, frozen: what every reader of the live run sees (the HUD, the
status line, the console, the summary's live part), built once a control tick by the process
from its parts, so none of them reaches into the process or sees two parts at two moments.

Pure: values in, values out. ``waiting_for`` says, in words, what engagement still waits for;
``status`` is the console's line."""

from __future__ import annotations

import math
from dataclasses import dataclass

from rps_gcs.mavlink.modes import mode_name
from rps_gcs.mavlink.timesync import SyncSample
from rps_gcs.mavlink.vehicle import VehicleState
from rps_gcs.station import LinkEstimate, StationTick, Telemetry
from rps_gcs.status import Status


@dataclass(frozen=True)
class StationSnapshot:
    t_s: float  # station time
    target_system: int | None  # the vehicle followed; None before one is heard
    vehicle: VehicleState  # what it last said about itself (HEARTBEAT, attitude, air data, position)
    latest: Telemetry | None  # the newest sample the station holds
    latest_synced: bool  # that sample is stamped on the vehicle's clock (by the TIMESYNC offset)
    speed_mps: float  # the newest sample's speed (the model's until one came)
    phase: str  # the engagement's phase (rps_gcs.session.engagement)
    engaged: bool
    tick: StationTick | None  # the last control tick (None before the first)
    n_yc_g: float | None  # the command it sent, total g
    link: LinkEstimate  # the trusted estimate
    loss: float | None  # telemetry loss over the loss window; None until it is full (session.link)
    last_arrival_s: float | None
    flowing: bool  # telemetry comes at the requested rate
    clock: SyncSample | None  # the best TIMESYNC exchange (None: the vehicle's clock is unknown)
    suspect: str  # why the measured link does not add up ("" when it does)
    failsafe: bool  # the telemetry failsafe (silence)
    limits_known: bool  # the adapter has the autopilot's limits it needs to engage
    alerts: tuple[str, ...]  # rps_gcs.session.health: what the pilot must see now
    age_bound_s: float  # the oldest sample the station flies (station.max_sample_age_s)

    @property
    def heard(self) -> bool:
        return self.target_system is not None

    @property
    def sample_age_s(self) -> float:
        """The newest sample's age on the vehicle's clock (inf before any)."""
        return self.t_s - self.latest.t_meas_s if self.latest is not None else math.inf

    @property
    def mode(self) -> str:
        return mode_name(self.vehicle.autopilot, self.vehicle.custom_mode)

    @property
    def waiting_for(self) -> str:
        """What engagement still waits for ("" once engaged or it may engage): a vehicle that
        streams (the first autopilot that does is followed: rps_gcs.mavlink.endpoint), telemetry
        at the requested rate, the vehicle's clock (TIMESYNC), a consistent link, a fresh newest
        sample and the autopilot's limits."""
        if self.engaged:
            return ""
        if self.target_system is None or self.latest is None:
            return "a vehicle's telemetry"
        if not self.flowing:
            return "telemetry at the requested rate"
        if not (self.clock is not None and self.latest_synced and self.link.valid):
            # a sample stamped before the offset was known is aged by the configured downlink: unjudged
            return "a TIMESYNC clock offset (the age of every sample is measured against it)"
        if self.suspect:
            return f"a consistent link ({self.suspect})"
        age = self.sample_age_s
        if not age <= self.age_bound_s:
            return f"fresh telemetry (the newest sample is {age:.2f} s old)"
        if not self.limits_known:
            return "the autopilot's limits"
        return ""

    def status(self) -> Status:
        """The console's status line."""
        nan, latest, tick = math.nan, self.latest, self.tick
        loss = self.loss if latest is not None and self.loss is not None else nan  # None: not judged yet
        return Status(
            t_s=self.t_s, heard=self.heard, phase=self.phase, mode=self.mode,
            rtt_s=self.link.rtt_s if self.link.valid else nan, loss=loss,
            gamma_rad=latest.theta_rad if latest is not None else nan,
            gamma_ref_rad=tick.theta_ref_rad if tick is not None else nan,
            n_yc_g=self.n_yc_g if self.n_yc_g is not None else nan,
            lambda_hat=tick.lambda_hat if tick is not None else nan, failsafe=self.failsafe and latest is not None,
            alerts=self.alerts, waiting_for=self.waiting_for,
            sample_age_s=self.sample_age_s if latest is not None else nan)
