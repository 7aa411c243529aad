"""The emulator's config file (configs/emu.toml), read into frozen, validated pydantic models.

Sections: [vehicle] (airframe file, plant rate), [mavlink] (ids), [failsafe], [rates]
(telemetry rates in Hz, 0 = off), [position] (start point), [uncertainty] (the same
section as configs/case*.toml), [link] (uplink/downlink specs handed to ``build_link``),
[stats] and a top-level ``seed``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, Mapping

from pydantic import Field, field_validator, model_validator

from rps_gcs.config_base import ConfigError, apply_overrides, build, load_toml
from rps_gcs.config_base import ConfigModel
from rps_vehicle_emu.config import AirframeFile, load_airframe, resolve_relative
from rps_vehicle_emu.emu.modes import PLANE_MODES
from rps_vehicle_emu.vehicle.params import JsbsimPlant, Uncertainty

MAX_RATE_HZ = 500.0  # a stream can never beat the plant clock; checked against plant_rate_hz too


class VehicleSection(ConfigModel):
    file: str = Field("vehicle.toml", description="the airframe file, relative to this file")
    plant_rate_hz: int = Field(500, ge=500, le=5000, description="the flight model's integration rate")
    model: Literal["nonlinear", "jsbsim"] = Field(
        "nonlinear", description="nonlinear: eqs. (1)-(3) of the airframe file; jsbsim: a JSBSim aircraft "
                                 "([vehicle.jsbsim], docs/jsbsim.md)")
    jsbsim: JsbsimPlant = Field(default_factory=JsbsimPlant, description="used when model = 'jsbsim'")

    def describe(self) -> str:
        """What the emulator flies, in words (its log's first line, the demo's banner)."""
        if self.model == "jsbsim":
            return f"JSBSim {self.jsbsim.aircraft}"
        return f"the paper's model (eqs. 1-3 of {self.file})"

    @model_validator(mode="after")
    def _fdm_divides_plant(self) -> "VehicleSection":
        if self.model == "jsbsim" and self.plant_rate_hz % self.jsbsim.fdm_rate_hz:
            raise ValueError("jsbsim.fdm_rate_hz: must divide vehicle.plant_rate_hz")
        return self


class MavlinkSection(ConfigModel):
    sysid: int = Field(1, ge=1, le=255)
    compid: int = Field(1, ge=1, le=255)
    gcs_sysid: int = Field(255, ge=1, le=255, description="SET_ATTITUDE_TARGET is accepted only from this system")

    @model_validator(mode="after")
    def _distinct_ids(self) -> "MavlinkSection":
        if self.sysid == self.gcs_sysid:
            raise ValueError("gcs_sysid: must differ from sysid")
        return self


class FailsafeSection(ConfigModel):
    timeout_s: float = Field(1.0, ge=0.05, le=60.0, description="no valid command for this long: the CAS holds 1 g")


def _rate(default: float) -> Any:
    return Field(default, ge=0, le=MAX_RATE_HZ, description="Hz; 0 disables the stream")


class RatesSection(ConfigModel):
    """Default telemetry rates [Hz]; 0 disables a stream. SET_MESSAGE_INTERVAL changes them live."""

    heartbeat_hz: float = Field(1.0, gt=0, le=MAX_RATE_HZ, description="Hz, > 0: peers need a heartbeat to connect")
    attitude_hz: float = _rate(50.0)
    attitude_quaternion_hz: float = _rate(0.0)
    highres_imu_hz: float = _rate(1.0)
    scaled_imu_hz: float = _rate(1.0)
    raw_imu_hz: float = _rate(0.0)
    global_position_int_hz: float = _rate(1.0)
    local_position_ned_hz: float = _rate(1.0)
    vfr_hud_hz: float = _rate(1.0)
    sys_status_hz: float = _rate(1.0)
    system_time_hz: float = _rate(1.0)


class PositionSection(ConfigModel):
    """Where the flight starts; the course is due north (yaw 0), so lat advances with downrange."""

    lat_deg: float = Field(47.397742, ge=-85.0, le=85.0)
    lon_deg: float = Field(8.545594, ge=-180.0, le=180.0)
    home_alt_m: float = Field(0.0, ge=-500.0, le=10000.0, description="GLOBAL_POSITION_INT.relative_alt = H - this")


class StatsSection(ConfigModel):
    interval_s: float = Field(5.0, ge=0, le=3600.0, description="periodic stats line on stderr; 0: only at exit")


class ArduPilotSection(ConfigModel):
    """The ArduPlane personality (docs/protocol.md, "ArduPlane personality")."""

    initial_mode: int = Field(5, description="HEARTBEAT.custom_mode at boot, an ArduPlane mode number (5: FBWA)")
    ptch_lim_max_deg: float = Field(20.0, gt=0, le=90.0, description="PTCH_LIM_MAX_DEG")
    ptch_lim_min_deg: float = Field(-25.0, ge=-90.0, lt=0, description="PTCH_LIM_MIN_DEG")
    guid_timeout_s: float = Field(3.0, ge=0.1, le=60.0, description="GUID_TIMEOUT (3000 ms hard-coded in older "
                                                                    "ArduPlane)")
    k_theta_per_s: float = Field(2.5, ge=0.1, le=10.0, description="the emulator's pitch-attitude loop gain "
                                                                   "(not ArduPlane's)")

    @field_validator("initial_mode")
    @classmethod
    def _plane_mode(cls, v: int) -> int:
        if v not in PLANE_MODES:
            raise ValueError(f"not an ArduPlane mode number: {v}")
        return v


class SigningSection(ConfigModel):
    key_file: str = Field("", description="'': unsigned. 32 raw bytes or a passphrase line (sha256), as rps-gcs")


LinkSpec = str | Mapping[str, Any] | None  # as stored: a table is kept read-only (MappingProxyType)


def _link_field() -> Any:
    return Field("delay 250ms", description="a tc-netem string ('delay 250ms 20ms loss 1%') or a table "
                                            "(rps_vehicle_emu.link.spec)")


class LinkSection(ConfigModel):
    """Impairment specs, one per direction, given verbatim to ``link.factory.build_link``:
    a tc-netem string ("delay 250ms 20ms loss 1%") or a table. Parsed by the factory, not here."""

    uplink: str | dict[str, Any] | None = _link_field()
    downlink: str | dict[str, Any] | None = _link_field()

    @field_validator("uplink", "downlink", mode="before")
    @classmethod
    def _netem_or_table(cls, v: Any) -> Any:
        if v is not None and not isinstance(v, (str, dict, MappingProxyType)):
            raise ValueError(f"expected a netem string or a table, got {type(v).__name__}")
        return dict(v) if isinstance(v, MappingProxyType) else v

    @field_validator("uplink", "downlink")
    @classmethod
    def _read_only(cls, v: Any) -> Any:
        return MappingProxyType(v) if isinstance(v, dict) else v


class EmuFile(ConfigModel):
    """An emulator config file (configs/emu.toml)."""

    name: str = ""
    description: str = ""
    seed: int = Field(1, ge=0)
    personality: Literal["rps", "ardupilot"] = "rps"
    vehicle: VehicleSection = Field(default_factory=VehicleSection)
    mavlink: MavlinkSection = Field(default_factory=MavlinkSection)
    failsafe: FailsafeSection = Field(default_factory=FailsafeSection)
    rates: RatesSection = Field(default_factory=RatesSection)
    position: PositionSection = Field(default_factory=PositionSection)
    stats: StatsSection = Field(default_factory=StatsSection)
    uncertainty: Uncertainty = Field(default_factory=Uncertainty)
    ardupilot: ArduPilotSection = Field(default_factory=ArduPilotSection)
    signing: SigningSection = Field(default_factory=SigningSection)
    link: LinkSection = Field(default_factory=LinkSection)

    @model_validator(mode="after")
    def _rates_within_plant(self) -> "EmuFile":
        for name, v in self.rates.model_dump().items():
            if v > self.vehicle.plant_rate_hz:
                raise ValueError(f"rates: rates.{name} ({v} Hz) exceeds vehicle.plant_rate_hz")
        return self


@dataclass(frozen=True)
class EmuConfig:
    path: str
    file: EmuFile
    link: LinkSection
    airframe: AirframeFile


def load_emu_config(path: str | Path, overrides: list[str] = (), seed: int | None = None,
                    uplink: str | None = None, downlink: str | None = None) -> EmuConfig:
    """Read configs/emu.toml (+ ``section.key=value`` overrides and CLI flags); the airframe
    file is resolved relative to the emu file. Raises ConfigError(file, key, reason)."""
    table = apply_overrides(load_toml(path), list(overrides))
    if seed is not None:
        table["seed"] = seed
    for direction, spec in (("uplink", uplink), ("downlink", downlink)):
        if spec is not None:
            if not isinstance(table.setdefault("link", {}), dict):
                raise ConfigError(path, "link", "expected a table")
            table["link"][direction] = spec
    file_cfg = build(EmuFile, table, path, overrides=overrides)
    airframe = load_airframe(resolve_relative(path, file_cfg.vehicle.file))
    return EmuConfig(str(path), file_cfg, file_cfg.link, airframe)
