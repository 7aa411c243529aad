"""An airframe profile: the identified model of one vehicle, as rps-ident writes it (TOML)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from rps_gcs.config.loader import build, load_toml


@dataclass(frozen=True)
class AirframeProfile:
    """The station's model of one airframe: n_y = K/(T s + 1) e^{-d s} n_yc around trim."""

    name: str
    V_trim_mps: float  # airspeed in the identification's level segments
    T_bar_s: float  # first-order lag of the load response to n_yc as carried on the wire
    vehicle_delay_s: float = 0.0  # dead time beyond the uplink (the autopilot's own loops)
    load_gain: float = 1.0  # K: steady n_y per n_yc (1 when the carrier is exact)
    trim_thrust: float = 0.5  # 0..1 in level flight at V_trim
    k_climb: float = 1.5  # thrust per unit sin(gamma)
    source: str = ""  # how it was made (command line, tlog)
    fit_rms_g: float = 0.0  # residual of the fit
    fit_r2: float = 0.0  # fraction of the load variance the model explains
    T_bar_std_s: float = 0.0  # 1-sigma from the fit's Jacobian (white-residual assumption: optimistic)
    vehicle_delay_std_s: float = 0.0
    samples: int = 0

    def validate(self) -> None:
        if not 1.0 <= self.V_trim_mps <= 400.0:
            raise ValueError(f"V_trim_mps: must lie in [1, 400] m/s, got {self.V_trim_mps}")
        if not 0.01 <= self.T_bar_s <= 10.0:
            raise ValueError(f"T_bar_s: must lie in [0.01, 10] s, got {self.T_bar_s}")
        if not 0.0 <= self.vehicle_delay_s <= 2.0:
            raise ValueError(f"vehicle_delay_s: must lie in [0, 2] s, got {self.vehicle_delay_s}")
        if not 0.2 <= self.load_gain <= 5.0:
            raise ValueError(f"load_gain: must lie in [0.2, 5], got {self.load_gain}")
        if not 0.0 <= self.trim_thrust <= 1.0:
            raise ValueError(f"trim_thrust: must lie in [0, 1], got {self.trim_thrust}")
        if not 0.0 <= self.k_climb <= 10.0:
            raise ValueError(f"k_climb: must lie in [0, 10], got {self.k_climb}")


@dataclass(frozen=True)
class _ProfileFile:
    airframe: AirframeProfile


def load_profile(path: str | Path) -> AirframeProfile:
    """Read a profile TOML (an ``[airframe]`` table); errors name the file and the key."""
    return build(_ProfileFile, load_toml(path), path).airframe


def _toml_value(v) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return repr(round(v, 6))
    return repr(v)


def write_profile(path: str | Path, profile: AirframeProfile, header: str = "") -> None:
    """Write the profile as TOML (atomically: a crash never leaves half a profile)."""
    profile.validate()
    lines = [f"# {ln}" if ln else "#" for ln in header.splitlines()]
    lines += ["[airframe]"] + [f"{k} = {_toml_value(v)}" for k, v in asdict(profile).items()]
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(p)
