"""An airframe profile: the identified model of one vehicle, as rps-ident writes it (TOML)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field

from rps_gcs.config_base import build, load_toml
from rps_gcs.config_base import ConfigModel
from rps_gcs.safe_files import write_atomic


class AirframeProfile(ConfigModel):
    """The station's model of one airframe: n_y = K/(T s + 1) e^{-d s} n_yc around trim."""

    name: str
    V_trim_mps: float = Field(ge=1.0, le=400.0, description="airspeed in the identification's level segments")
    T_bar_s: float = Field(ge=0.01, le=10.0, description="first-order lag of the load response to n_yc "
                                                         "as carried on the wire")
    vehicle_delay_s: float = Field(0.0, ge=0, le=2.0, description="dead time beyond the uplink "
                                                                  "(the autopilot's own loops)")
    load_gain: float = Field(1.0, ge=0.2, le=5.0, description="K: steady n_y per n_yc (1 when the carrier is exact)")
    trim_thrust: float = Field(0.5, ge=0, le=1.0, description="thrust 0..1 in level flight at V_trim")
    k_climb: float = Field(1.5, ge=0, le=10.0, description="thrust per unit sin(gamma)")
    source: str = Field("", description="how it was made (command line, tlog)")
    fit_rms_g: float = Field(0.0, description="residual of the fit")
    fit_r2: float = Field(0.0, description="fraction of the load variance the model explains")
    T_bar_std_s: float = Field(0.0, description="1-sigma from the fit's Jacobian (white-residual assumption: "
                                                "optimistic)")
    vehicle_delay_std_s: float = 0.0
    samples: int = Field(0, description="samples in the fit")


class AirframeProfileFile(ConfigModel):
    """An airframe profile file (configs/airframes/*.toml): one [airframe] table."""

    airframe: AirframeProfile


def load_profile(path: str | Path) -> AirframeProfile:
    """Read a profile TOML (an ``[airframe]`` table); errors name the file and the key."""
    return build(AirframeProfileFile, load_toml(path), path).airframe


def _toml_value(v) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return repr(round(v, 6))
    return repr(v)


def write_profile(path: str | Path, profile: AirframeProfile, header: str = "") -> None:
    """Write the profile as TOML (atomically: a crash never leaves half a profile)."""
    profile = AirframeProfile.model_validate(profile.model_dump())  # model_copy(update=...) skips validation
    lines = [f"# {ln}" if ln else "#" for ln in header.splitlines()]
    lines += ["[airframe]"] + [f"{k} = {_toml_value(v)}" for k, v in profile.model_dump().items()]
    write_atomic(Path(path), "\n".join(lines) + "\n")  # refuses a symlink (issue 28)
