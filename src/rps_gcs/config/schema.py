"""The station's configuration sections (shared by rps-gcs and the lockstep simulation)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from rps_gcs.control.lqr import LqrParams
from rps_gcs.control.spasm import SpasmParams
from rps_gcs.pilot.reference import PrefilterParams, ProfileParams


@dataclass(frozen=True)
class LinkDelays:
    """Uplink and downlink delays [s], kept apart everywhere (docs/paper.md, point 6)."""

    uplink_delay_s: float = 0.0
    downlink_delay_s: float = 0.0

    def validate(self) -> None:
        for name in ("uplink_delay_s", "downlink_delay_s"):
            v = getattr(self, name)
            if not 0.0 <= v <= 5.0:
                raise ValueError(f"{name}: must lie in [0, 5] s, got {v}")


@dataclass(frozen=True)
class PredictorConfig:
    kind: Literal["paper", "history", "none"] = "history"
    # "known": the configured link delays (the paper); "measured": telemetry age from the
    # vehicle's timestamps and the TIMESYNC clock offset, uplink = RTT/2 (rps-gcs only).
    horizon: Literal["known", "measured"] = "known"
    # Known link delays the predictor assumes. Unset: the simulation uses the true [link] values.
    uplink_delay_s: float | None = None
    downlink_delay_s: float | None = None
    T_bar_s: float = 0.28
    V_mps: float = 246.0
    theta0_rad: float = 0.0
    # the vehicle's own dead time beyond the uplink (an identified airframe profile): the
    # prediction and the reference preview reach this much further ahead
    vehicle_delay_s: float = 0.0

    def validate(self) -> None:
        for name in ("uplink_delay_s", "downlink_delay_s"):
            v = getattr(self, name)
            if v is not None and not 0.0 <= v <= 5.0:
                raise ValueError(f"{name}: must lie in [0, 5] s, got {v}")
        # T_bar_s = 1e-300 passed "> 0" and gave a non-finite Phi (every command NaN)
        if not 0.01 <= self.T_bar_s <= 10.0:
            raise ValueError(f"T_bar_s: must lie in [0.01, 10] s, got {self.T_bar_s}")
        if abs(self.theta0_rad) > 1.2:
            raise ValueError(f"theta0_rad: |theta0| must be <= 1.2 rad, got {self.theta0_rad}")
        if not 1.0 <= self.V_mps <= 3000.0:
            raise ValueError(f"V_mps: must lie in [1, 3000] m/s, got {self.V_mps}")
        if not 0.0 <= self.vehicle_delay_s <= 2.0:
            raise ValueError(f"vehicle_delay_s: must lie in [0, 2] s, got {self.vehicle_delay_s}")


@dataclass(frozen=True)
class ControllerConfig:
    kind: Literal["spasm", "lqr", "direct"] = "spasm"
    n_yc_min_g: float = -3.0  # incremental command limits the station applies
    n_yc_max_g: float = 7.0
    # ``direct``: a proportional pilot model on the displayed angle error (g per rad).
    direct_gain_g_per_rad: float = 8.0
    spasm: SpasmParams = field(default_factory=SpasmParams)
    lqr: LqrParams = field(default_factory=LqrParams)

    def validate(self) -> None:
        if not -20.0 <= self.n_yc_min_g < 0.0:
            raise ValueError(f"n_yc_min_g: must lie in [-20, 0) g (incremental), got {self.n_yc_min_g}")
        if not 0.0 < self.n_yc_max_g <= 20.0:
            raise ValueError(f"n_yc_max_g: must lie in (0, 20] g (incremental), got {self.n_yc_max_g}")
        if not 0.0 <= self.direct_gain_g_per_rad <= 1000.0:
            raise ValueError(f"direct_gain_g_per_rad: must lie in [0, 1000], got {self.direct_gain_g_per_rad}")


@dataclass(frozen=True)
class ReferenceConfig:
    profile: ProfileParams = field(default_factory=ProfileParams)
    prefilter: PrefilterParams = field(default_factory=PrefilterParams)
    # x_c(t + tau) in eq. (29): "hold" = prefilter propagated across the uplink delay with the
    # stick held; "now" = the prefilter's present value and rate.
    preview: Literal["hold", "now"] = "hold"


@dataclass(frozen=True)
class StationConfig:
    control_rate_hz: float = 100.0

    def validate(self) -> None:
        if not 1.0 <= self.control_rate_hz <= 1000.0:
            raise ValueError(f"control_rate_hz: must lie in [1, 1000], got {self.control_rate_hz}")
