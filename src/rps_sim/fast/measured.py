"""The measured horizon's inputs for the kernel, computed before the run.

What the station measures of the link (rps_sim.measured_link.MeasuredIntake: TIMESYNC replies
and telemetry stamps into the TimesyncEstimator and LinkMonitor) depends only on the link's
timing, which links.link_plan decides before the run, never on the plant. So the very intake
lockstep.run drives is driven here, control tick by control tick with the same deliveries, on
stand-ins for the Station and the samples that keep only what it reads (the samples' vehicle
stamps). Out come, per downlink delivery, the sample's measurement time on the station clock, and
per control tick the link row the kernel's Station.tick reads (layout.LINK_*): whether the
measured link is trusted, the uplink (vehicle dead time included) it predicts across, and the
preview's step for that uplink (the Station's own Prefilter.preview_gains, memoised by tau).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

import rps_sim.fast.layout as L
from rps_gcs.station import LinkEstimate, Station
from rps_sim.fast.laws import flatten
from rps_sim.links import LinkPlan
from rps_sim.measured_link import MeasuredIntake
from rps_sim.schedule import ScheduleReader


class _Stamp(NamedTuple):
    """A telemetry sample as MeasuredIntake reads it: only its vehicle stamp matters here."""

    t_s: float
    gamma_rad: float = 0.0
    n_y_g: float = 1.0


class _Stamps:
    """The Station as MeasuredIntake uses it: the configured delays, and ingest (which records
    each stamped sample's measurement time, in delivery order)."""

    def __init__(self, station: Station):
        self.uplink_s, self.downlink_s = station.uplink_s, station.downlink_s
        self.t_meas: list[float] = []

    def ingest(self, tm) -> None:
        self.t_meas.append(tm.t_meas_s)


@dataclass
class MeasuredLink:
    down_t_meas: np.ndarray  # float64[len(downlink)]: each delivery's t_meas on the station clock
    rows: np.ndarray  # float64[n_ticks, LINK_ROW]: the link row of each control tick
    estimates: list[LinkEstimate]  # the station's estimate at each control tick


def measured_link(station: Station, plan: LinkPlan, telemetry_rate_hz: float, dt_s: float, n_ticks: int,
                  spt: int, sptm: int) -> MeasuredLink:
    """The measured link of a run as lockstep.run's MeasuredIntake sees it at each of its n_ticks
    control ticks (plant steps k = i * spt, t = k * dt; sample i sent at step i * sptm)."""
    stamps = _Stamps(station)
    intake = MeasuredIntake(stamps, plan.timesync, telemetry_rate_hz)  # type: ignore[arg-type]
    down = ScheduleReader(plan.downlink)
    rows = np.empty((n_ticks, L.LINK_ROW))
    estimates: list[LinkEstimate] = []
    est, row = None, None
    for i in range(n_ticks):
        t = (i * spt) * dt_s
        before = (len(stamps.t_meas), intake.replies_taken)
        intake.take(t, [(t_arr, _Stamp(0.0 + (p * sptm) * dt_s)) for t_arr, p in down.due(t)])
        if est is None or (len(stamps.t_meas), intake.replies_taken) != before:
            est = intake.estimate  # it moves only when a reply or a sample was taken
            row = _row(station, est)
        rows[i] = row
        estimates.append(est)
    t_meas = np.full(len(plan.downlink), np.nan)  # deliveries after the last tick are never taken
    t_meas[:len(stamps.t_meas)] = stamps.t_meas
    return MeasuredLink(t_meas, rows, estimates)


def _row(station: Station, est: LinkEstimate) -> np.ndarray:
    """Station.tick's per-tick link values at the estimate ``est`` (layout.LINK_*)."""
    use = station.measured_horizon and station.trusts(est)
    up = (est.uplink_s if use else station.uplink_s) + station.vehicle_delay_s
    row = np.empty(L.LINK_ROW)
    row[L.LINK_USE], row[L.LINK_UP] = float(use), up
    hold = station.ref_cfg.preview == "hold"  # "now" previews nothing
    row[L.LINK_PREVIEW:] = flatten(station.prefilter.preview_gains(up)) if hold else 0.0
    return row
