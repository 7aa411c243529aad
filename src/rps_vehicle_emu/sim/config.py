"""The lockstep simulation's config file (configs/case*.toml), read into one frozen dataclass."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from rps_gcs.config import ConfigError, apply_overrides, build, load_toml
from rps_gcs.config.schema import ControllerConfig, LinkDelays, PredictorConfig, ReferenceConfig, StationConfig
from rps_vehicle_emu.config import AirframeFile, load_airframe, resolve_relative
from rps_vehicle_emu.vehicle.params import Uncertainty


@dataclass(frozen=True)
class SimSection:
    duration_s: float = 20.0
    plant_rate_hz: int = 1000
    telemetry_rate_hz: int = 100
    seed: int = 0

    def validate(self) -> None:
        if not 0.0 < self.duration_s <= 3600.0:
            raise ValueError(f"duration_s: must lie in (0, 3600], got {self.duration_s}")
        if self.plant_rate_hz < 500:
            raise ValueError(f"plant_rate_hz: must be >= 500, got {self.plant_rate_hz}")
        if self.telemetry_rate_hz <= 0 or self.plant_rate_hz % self.telemetry_rate_hz:
            raise ValueError("telemetry_rate_hz: must divide plant_rate_hz")
        if self.seed < 0:
            raise ValueError("seed: must be >= 0")


@dataclass(frozen=True)
class VehicleSection:
    file: str = "vehicle.toml"
    # "nonlinear": eqs. (1)-(3) with the three-loop CAS. "first_order": the paper's own
    # idealisation (eq. 5 + kinematics), to separate model from method (docs/results.md).
    model: Literal["nonlinear", "first_order"] = "nonlinear"
    first_order_T_s: float = 0.28

    def validate(self) -> None:
        if self.first_order_T_s <= 0:
            raise ValueError("first_order_T_s: must be > 0")


@dataclass(frozen=True)
class SimConfigFile:
    name: str = ""
    description: str = ""
    sim: SimSection = field(default_factory=SimSection)
    vehicle: VehicleSection = field(default_factory=VehicleSection)
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    link: LinkDelays = field(default_factory=LinkDelays)  # the true link in the simulation
    station: StationConfig = field(default_factory=StationConfig)
    predictor: PredictorConfig = field(default_factory=PredictorConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)


@dataclass(frozen=True)
class SimConfig:
    path: str
    file: SimConfigFile
    airframe: AirframeFile

    @property
    def predictor_uplink_s(self) -> float:
        p = self.file.predictor
        return self.file.link.uplink_delay_s if p.uplink_delay_s is None else p.uplink_delay_s

    @property
    def predictor_downlink_s(self) -> float:
        p = self.file.predictor
        return self.file.link.downlink_delay_s if p.downlink_delay_s is None else p.downlink_delay_s


def load_sim_config(path: str | Path, overrides: list[str] = (), seed: int | None = None) -> SimConfig:
    table = apply_overrides(load_toml(path), list(overrides))
    if seed is not None:
        table = apply_overrides(table, [f"sim.seed={seed}"])
    file_cfg = build(SimConfigFile, table, path)
    s = file_cfg.sim
    for name, rate in (("station.control_rate_hz", file_cfg.station.control_rate_hz),):
        ratio = s.plant_rate_hz / rate
        if abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(path, name, f"must divide sim.plant_rate_hz ({s.plant_rate_hz})")
    airframe_path = resolve_relative(path, file_cfg.vehicle.file)
    return SimConfig(str(path), file_cfg, load_airframe(airframe_path))
