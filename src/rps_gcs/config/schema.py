"""The station's configuration sections (shared by rps-gcs and the lockstep simulation)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from rps_gcs.config_base import ConfigModel
from rps_gcs.control.dsmc import DsmcParams
from rps_gcs.control.lqr import LqrParams
from rps_gcs.control.spasm import SpasmParams
from rps_gcs.pilot.reference import PrefilterParams, ProfileParams

DELAY_MAX_S = 5.0


class LinkDelays(ConfigModel):
    """Uplink and downlink delays [s], kept apart everywhere (docs/paper.md, point 6)."""

    uplink_delay_s: float = Field(0.0, ge=0, le=DELAY_MAX_S)
    downlink_delay_s: float = Field(0.0, ge=0, le=DELAY_MAX_S)


class PredictorConfig(ConfigModel):
    kind: Literal["paper", "paper_implicit", "history", "smith", "filtered_smith", "none"] = "history"
    # "known": the configured link delays (the paper); "measured": telemetry age from the
    # vehicle's timestamps and the TIMESYNC clock offset, uplink = RTT/2 (rps-gcs only).
    horizon: Literal["known", "measured"] = Field(
        "known", description="known: the configured delays; measured: telemetry age and RTT/2 (rps-gcs only)")
    # Known link delays the predictor assumes. Unset: the simulation uses the true [link] values.
    uplink_delay_s: float | None = Field(
        None, ge=0, le=DELAY_MAX_S, description="the delay the predictor assumes; unset: the simulation's true [link]")
    downlink_delay_s: float | None = Field(
        None, ge=0, le=DELAY_MAX_S, description="the delay the predictor assumes; unset: the simulation's true [link]")
    # T_bar_s = 1e-300 passed "> 0" and gave a non-finite Phi (every command NaN)
    T_bar_s: float = Field(0.28, ge=0.01, le=10.0, description="first-order lag of the load response")
    V_mps: float = Field(246.0, ge=1.0, le=3000.0, description="airspeed of the linear model")
    theta0_rad: float = Field(0.0, ge=-1.2, le=1.2, description="flight-path angle the model is linearised at")
    # the vehicle's own dead time beyond the uplink (an identified airframe profile): the
    # prediction and the reference preview reach this much further ahead
    vehicle_delay_s: float = Field(0.0, ge=0, le=2.0, description="the vehicle's own dead time beyond the uplink")
    # the measured horizon's bound: 2 s round trips (the longest flown on ArduPlane and PX4) with
    # 1 s to spare; a measurement beyond it is a broken clock or a backlog, not a link to predict over
    max_horizon_s: float = Field(3.0, gt=0, le=2 * DELAY_MAX_S + 2.0,
                                 description="measured horizon: a measured link longer than this is not flown")


class ControllerConfig(ConfigModel):
    kind: Literal["spasm", "lqr", "dsmc", "direct"] = "spasm"
    # The names stay (many files and the fast engine read them); the text says what they bound:
    # n_yc_max_g = 7 let commands reach 8.0 g total, which the old wording did not say (issue 28).
    n_yc_min_g: float = Field(-3.0, ge=-20.0, lt=0,
                              description="lowest command the station sends, as an increment over 1 g (n_yc - 1) "
                                          "[g]: -3 is a total load command of -2 g")
    n_yc_max_g: float = Field(7.0, gt=0, le=20.0,
                              description="highest command the station sends, as an increment over 1 g (n_yc - 1) "
                                          "[g]: 7 is a total load command of 8 g")
    # ``direct``: a proportional pilot model on the displayed angle error (g per rad).
    direct_gain_g_per_rad: float = Field(8.0, ge=0, le=1000.0,
                                         description="direct: a proportional pilot on the displayed angle error")
    spasm: SpasmParams = Field(default_factory=SpasmParams)
    lqr: LqrParams = Field(default_factory=LqrParams)
    dsmc: DsmcParams = Field(default_factory=DsmcParams)


class ReferenceConfig(ConfigModel):
    profile: ProfileParams = Field(default_factory=ProfileParams)
    prefilter: PrefilterParams = Field(default_factory=PrefilterParams)
    # x_c(t + tau) in eq. (29): "hold" = prefilter propagated across the uplink delay with the
    # stick held; "now" = the prefilter's present value and rate.
    preview: Literal["hold", "now"] = Field(
        "hold", description="x_c(t + tau): hold = prefilter propagated with the stick held; now = its present value")


class StationConfig(ConfigModel):
    control_rate_hz: float = Field(100.0, ge=1.0, le=1000.0)
