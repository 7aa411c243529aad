"""Vehicle configuration: the airframe file (configs/vehicle.toml) and the uncertainty section."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import Field

from rps_gcs.config_base import ConfigError, build, load_toml
from rps_gcs.config_base import ConfigModel
from rps_vehicle_emu.vehicle.params import (Aero, Airframe, Atmosphere, CasGains, CommandLimits, InitialCondition,
                                            SpeedHold, Uncertainty, VehicleParams)


class AirframeFile(ConfigModel):
    """configs/vehicle.toml."""

    airframe: Airframe
    aero: Aero
    cas: CasGains = Field(default_factory=CasGains)
    speed_hold: SpeedHold = Field(default_factory=SpeedHold)
    atmosphere: Atmosphere = Field(default_factory=Atmosphere)
    initial: InitialCondition = Field(default_factory=InitialCondition)
    limits: CommandLimits = Field(default_factory=CommandLimits)
    source: str = Field("", description="where the numbers come from (documentation only)")

    @property
    def params(self) -> VehicleParams:
        return VehicleParams(airframe=self.airframe, aero=self.aero, cas=self.cas, speed_hold=self.speed_hold,
                             atmosphere=self.atmosphere)


def load_airframe(path: str | Path) -> AirframeFile:
    return build(AirframeFile, load_toml(path), path)


def resolve_relative(base_file: str | Path, name: str) -> Path:
    p = Path(name)
    return p if p.is_absolute() else Path(base_file).resolve().parent / p


__all__ = ["AirframeFile", "InitialCondition", "CommandLimits", "Uncertainty", "load_airframe",
           "resolve_relative", "ConfigError", "Any"]
