"""Vehicle configuration: the airframe file (configs/vehicle.toml) and the uncertainty section."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rps_gcs.config import ConfigError, build, load_toml
from rps_vehicle_emu.vehicle.params import (Aero, Airframe, Atmosphere, CasGains, SpeedHold, Uncertainty,
                                            VehicleParams)


@dataclass(frozen=True)
class InitialCondition:
    V_mps: float = 246.0
    H_m: float = 8000.0
    gamma_rad: float = 0.0

    def validate(self) -> None:
        if not 50.0 <= self.V_mps <= 1000.0:
            raise ValueError(f"V_mps: must lie in [50, 1000], got {self.V_mps}")
        if not 0.0 <= self.H_m <= 20000.0:
            raise ValueError(f"H_m: must lie in [0, 20000], got {self.H_m}")
        if abs(self.gamma_rad) > 1.0:
            raise ValueError("gamma_rad: |gamma| must be <= 1 rad")


@dataclass(frozen=True)
class CommandLimits:
    """What the vehicle accepts as a total normal-load command (structural limits)."""

    n_yc_min_g: float = -2.0
    n_yc_max_g: float = 8.0

    def validate(self) -> None:
        if not -20.0 <= self.n_yc_min_g < 1.0:
            raise ValueError(f"n_yc_min_g: must lie in [-20, 1) g, got {self.n_yc_min_g}")
        if not 1.0 < self.n_yc_max_g <= 20.0:
            raise ValueError(f"n_yc_max_g: must lie in (1, 20] g, got {self.n_yc_max_g}")


@dataclass(frozen=True)
class AirframeFile:
    """configs/vehicle.toml."""

    airframe: Airframe
    aero: Aero
    cas: CasGains = field(default_factory=CasGains)
    speed_hold: SpeedHold = field(default_factory=SpeedHold)
    atmosphere: Atmosphere = field(default_factory=Atmosphere)
    initial: InitialCondition = field(default_factory=InitialCondition)
    limits: CommandLimits = field(default_factory=CommandLimits)
    source: str = ""  # where the numbers come from (documentation only)

    @property
    def params(self) -> VehicleParams:
        return VehicleParams(self.airframe, self.aero, self.cas, self.speed_hold, self.atmosphere)


def load_airframe(path: str | Path) -> AirframeFile:
    return build(AirframeFile, load_toml(path), path)


def resolve_relative(base_file: str | Path, name: str) -> Path:
    p = Path(name)
    return p if p.is_absolute() else Path(base_file).resolve().parent / p


__all__ = ["AirframeFile", "InitialCondition", "CommandLimits", "Uncertainty", "load_airframe",
           "resolve_relative", "ConfigError", "Any"]
