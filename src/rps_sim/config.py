"""The lockstep simulation's config file (configs/case*.toml), read into one frozen dataclass."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from rps_gcs.config import ConfigError, apply_overrides, blame, build, load_toml
from rps_gcs.config.model import ConfigModel
from rps_gcs.config.gcs import GcsStation
from rps_gcs.config.schema import ControllerConfig, LinkDelays, PredictorConfig, ReferenceConfig, StationConfig
from rps_gcs.pilot.model import PilotModelParams
from rps_vehicle_emu.config import AirframeFile, load_airframe, resolve_relative
from rps_vehicle_emu.link.spec import parse_spec
from rps_vehicle_emu.vehicle.params import JsbsimPlant, Uncertainty


class SimSection(ConfigModel):
    duration_s: float = Field(20.0, gt=0, le=3600.0)
    plant_rate_hz: int = Field(1000, ge=500, description="the flight model's integration rate")
    telemetry_rate_hz: int = Field(100, gt=0, description="must divide plant_rate_hz")
    seed: int = Field(0, ge=0)

    @model_validator(mode="after")
    def _telemetry_divides_plant(self) -> "SimSection":
        if self.plant_rate_hz % self.telemetry_rate_hz:
            raise ValueError("telemetry_rate_hz: must divide plant_rate_hz")
        return self


class VehicleSection(ConfigModel):
    file: str = Field("vehicle.toml", description="the airframe file, relative to this file")
    # "nonlinear": eqs. (1)-(3) with the three-loop CAS. "first_order": the paper's own
    # idealisation (eq. 5 + kinematics), to separate model from method (docs/results.md).
    # "jsbsim": a JSBSim aircraft with the same CAS ([vehicle.jsbsim], docs/jsbsim.md).
    model: Literal["nonlinear", "first_order", "jsbsim"] = Field(
        "nonlinear", description="nonlinear: eqs. (1)-(3) with the CAS; first_order: the paper's idealisation "
                                 "(eq. 5); jsbsim: a JSBSim aircraft ([vehicle.jsbsim])")
    first_order_T_s: float = Field(0.28, gt=0, description="the lag of the first_order model")
    jsbsim: JsbsimPlant = Field(default_factory=JsbsimPlant, description="used when model = 'jsbsim'")


class PilotSection(ConfigModel):
    source: Literal["profile", "model"] = Field(
        "profile", description="profile: the reference profile is the command; model: a crossover pilot model "
                               "flies the profile as its task (rps_gcs.pilot.model)")
    model: PilotModelParams = Field(default_factory=PilotModelParams)


def _netem_field(direction: str) -> Any:
    return Field(None, description=f"the true {direction} as a netem spec in rps-emu's grammar ('delay 250ms 20ms "
                                   f"loss 1%'); replaces {direction}_delay_s as the true link, whose default becomes "
                                   "the spec's delay")


class SimLinkSection(LinkDelays):
    """The true link in the simulation (sim only: rps-gcs's [link] is the plain LinkDelays).

    With a netem spec the spec is the true link of that direction. ``*_delay_s`` stays the
    nominal delay, the one the predictor assumes unless [predictor] sets its own; left out,
    it is the spec's ``delay``; set to anything else, the file is refused (a deliberate
    mismatch belongs in [predictor]). A spec's delay must lie within the ``*_delay_s`` bounds."""

    uplink_netem: str | None = _netem_field("uplink")
    downlink_netem: str | None = _netem_field("downlink")
    timesync_hz: float = Field(GcsStation.model_fields["timesync_hz"].default, ge=0.1, le=50.0,
                               description="the station's TIMESYNC request rate (rps-gcs [station] timesync_hz)")

    @field_validator("uplink_netem", "downlink_netem")
    @classmethod
    def _parses(cls, v: str | None) -> str | None:
        if v is not None:
            parse_spec(v)  # ValueError naming the bad token
        return v

    @model_validator(mode="before")
    @classmethod
    def _nominal_delay(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        data = dict(data)
        for d in ("uplink", "downlink"):
            spec = data.get(f"{d}_netem")
            try:
                mu = parse_spec(spec).delay_s if isinstance(spec, str) else None
            except ValueError:
                continue  # reported by _parses, against the key
            if mu is None:
                continue
            given = data.get(f"{d}_delay_s")
            if given is None:
                data[f"{d}_delay_s"] = mu
            elif isinstance(given, (int, float)) and abs(given - mu) > 1e-9:
                raise ValueError(f"{d}_netem: its delay {mu:g} s differs from {d}_delay_s = {given:g} s; give one "
                                 f"(the predictor's own assumption goes in predictor.{d}_delay_s)")
        return data


class SimConfigFile(ConfigModel):
    """A lockstep simulation case (configs/case*.toml)."""

    name: str = ""
    description: str = ""
    sim: SimSection = Field(default_factory=SimSection)
    vehicle: VehicleSection = Field(default_factory=VehicleSection)
    uncertainty: Uncertainty = Field(default_factory=Uncertainty)
    link: SimLinkSection = Field(default_factory=SimLinkSection, description="the true link in the simulation")
    station: StationConfig = Field(default_factory=StationConfig)
    predictor: PredictorConfig = Field(default_factory=PredictorConfig)
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    reference: ReferenceConfig = Field(default_factory=ReferenceConfig)
    pilot: PilotSection = Field(default_factory=PilotSection)


@dataclass(frozen=True)
class SimConfig:
    path: str
    file: SimConfigFile
    airframe: AirframeFile

    @property
    def limits(self):
        """The vehicle's n_yc limits: the airframe file's, or [vehicle.jsbsim.limits]."""
        v = self.file.vehicle
        return v.jsbsim.limits if v.model == "jsbsim" else self.airframe.limits

    @property
    def initial(self):
        """Where the vehicle starts (trim): the airframe file's [initial], or [vehicle.jsbsim.initial]."""
        v = self.file.vehicle
        return v.jsbsim.initial if v.model == "jsbsim" else self.airframe.initial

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
    file_cfg = build(SimConfigFile, table, path, overrides=overrides)
    s = file_cfg.sim
    rates = [("station.control_rate_hz", file_cfg.station.control_rate_hz)]
    if file_cfg.vehicle.model == "jsbsim":
        rates.append(("vehicle.jsbsim.fdm_rate_hz", file_cfg.vehicle.jsbsim.fdm_rate_hz))
    for name, rate in rates:
        ratio = s.plant_rate_hz / rate
        if abs(ratio - round(ratio)) > 1e-9:
            who = blame(name, None, overrides) or blame("sim.plant_rate_hz", path, overrides)
            raise ConfigError(who, name, f"must divide sim.plant_rate_hz ({s.plant_rate_hz})")
    per_sync = file_cfg.station.control_rate_hz / file_cfg.link.timesync_hz
    if abs(per_sync - round(per_sync)) > 1e-9:
        who = blame("link.timesync_hz", None, overrides) or blame("station.control_rate_hz", path, overrides)
        raise ConfigError(who, "link.timesync_hz",
                          f"must divide station.control_rate_hz ({file_cfg.station.control_rate_hz:g})")
    airframe_path = resolve_relative(path, file_cfg.vehicle.file)
    return SimConfig(str(path), file_cfg, load_airframe(airframe_path))
