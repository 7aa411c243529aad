"""configs/gcs.toml: the ground-station process's configuration."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from rps_gcs.config.loader import ConfigError, apply_overrides, build, load_toml
from rps_gcs.config.schema import ControllerConfig, LinkDelays, PredictorConfig, ReferenceConfig
from rps_gcs.control.speed_hold import SpeedHoldParams


@dataclass(frozen=True)
class GcsStation:
    control_rate_hz: float = 50.0
    sysid: int = 255
    compid: int = 190
    target_system: int = 0  # 0: follow the first autopilot heard
    telemetry_rate_hz: float = 50.0
    heartbeat_hz: float = 1.0
    timesync_hz: float = 2.0
    failsafe_timeout_s: float = 0.5
    profile_duration_s: float = 30.0  # after this the pilot's profile ends (metrics window)

    def validate(self) -> None:
        if not 1.0 <= self.control_rate_hz <= 500.0:
            raise ValueError(f"control_rate_hz: must lie in [1, 500], got {self.control_rate_hz}")
        if not 1 <= self.sysid <= 255:
            raise ValueError("sysid: must lie in [1, 255]")
        if not 0 <= self.compid <= 255:
            raise ValueError("compid: must lie in [0, 255]")
        if not 0 <= self.target_system <= 255:
            raise ValueError("target_system: must lie in [0, 255]")
        if not 1.0 <= self.telemetry_rate_hz <= 500.0:
            raise ValueError("telemetry_rate_hz: must lie in [1, 500]")
        for name in ("heartbeat_hz", "timesync_hz"):
            if not 0.1 <= getattr(self, name) <= 50.0:
                raise ValueError(f"{name}: must lie in [0.1, 50]")
        if not 0.05 <= self.failsafe_timeout_s <= 30.0:
            raise ValueError("failsafe_timeout_s: must lie in [0.05, 30]")
        if not 0.0 < self.profile_duration_s <= 86400.0:
            raise ValueError(f"profile_duration_s: must lie in (0, 86400] s, got {self.profile_duration_s}")


@dataclass(frozen=True)
class PilotConfig:
    source: Literal["profile", "manual_control"] = "profile"
    # MANUAL_CONTROL.x = -1000 (stick back, nose up) maps to +stick_full_scale_rad
    stick_full_scale_rad: float = 0.35

    def validate(self) -> None:
        if not 0.0 < self.stick_full_scale_rad <= 1.2:
            raise ValueError("stick_full_scale_rad: must lie in (0, 1.2]")


@dataclass(frozen=True)
class DisplayConfig:
    viewer: Literal["none", "spawn", "web"] = "none"
    memory_limit: str = "1GB"
    web_port: int = 9090
    grpc_port: int = 9876

    def validate(self) -> None:
        for name in ("web_port", "grpc_port"):
            if not 1 <= getattr(self, name) <= 65535:
                raise ValueError(f"{name}: must lie in [1, 65535], got {getattr(self, name)}")
        import re

        if not re.fullmatch(r"\d+(\.\d+)?\s*(B|KB|MB|GB|KiB|MiB|GiB|%)", self.memory_limit):
            raise ValueError(f"memory_limit: expected a size like '1GB', '512MiB' or '75%', got {self.memory_limit!r}")


@dataclass(frozen=True)
class AdapterConfig:
    """Which autopilot protocol to speak (rps_gcs.adapters) and whether to take control."""

    kind: Literal["auto", "rps", "ardupilot", "px4"] = "auto"  # auto: from HEARTBEAT.autopilot
    engage: bool = False  # send the mode change (GUIDED / OFFBOARD) and hand back on exit
    pitch_max_deg: float = 20.0  # ardupilot: keep within ArduPlane's PTCH_LIM_MAX_DEG
    pitch_min_deg: float = -25.0  # ardupilot: PTCH_LIM_MIN_DEG
    max_lead_deg: float = 15.0  # ardupilot: the command stays this close to the measured pitch
    px4_thrust: float = 0.6
    px4_roll_gain_per_s: float = 1.0
    # ardupilot: "station" flies the airspeed through SET_ATTITUDE_TARGET.thrust (speed_hold);
    # "autopilot" leaves throttle to TECS, which holds altitude and bleeds airspeed in a climb
    throttle: Literal["station", "autopilot"] = "station"
    # where V_trim and the trim thrust come from: the autopilot's AIRSPEED_CRUISE and
    # TRIM_THROTTLE, or [adapter.speed_hold] (an airframe profile sets it to "config")
    speed_hold_trim: Literal["autopilot", "config"] = "autopilot"
    speed_hold: SpeedHoldParams = field(default_factory=SpeedHoldParams)
    # ardupilot: read PTCH_LIM_*_DEG, ROLL_LIMIT_DEG, AIRSPEED_MIN before engaging; refuse without them
    require_autopilot_limits: bool = True
    stall_margin_mps: float = 2.0  # stall protection below AIRSPEED_MIN + this
    # px4 (OFFBOARD body rates): "station" flies the airspeed through SET_ATTITUDE_TARGET.thrust
    # ([adapter.speed_hold], trims per speed_hold_trim from FW_AIRSPD_TRIM / FW_THR_TRIM; the
    # pitch_*_deg bounds, stall_margin_mps and require_autopilot_limits apply with FW_P_LIM_*,
    # FW_AIRSPD_MIN); "constant" sends px4_thrust (nothing else holds the speed in rate offboard)
    px4_throttle: Literal["station", "constant"] = "station"
    px4_envelope_gain_per_s: float = 2.0  # px4: |q| <= this * the pitch margin left to FW_P_LIM_*
    px4_stall_hysteresis_mps: float = 1.5  # px4: stall protection ends this far above its guard

    def validate(self) -> None:
        if not 0.0 < self.pitch_max_deg <= 90.0:
            raise ValueError(f"pitch_max_deg: must lie in (0, 90], got {self.pitch_max_deg}")
        if not -90.0 <= self.pitch_min_deg < 0.0:
            raise ValueError(f"pitch_min_deg: must lie in [-90, 0), got {self.pitch_min_deg}")
        if not 0.0 < self.max_lead_deg <= 90.0:
            raise ValueError("max_lead_deg: must lie in (0, 90]")
        if not 0.0 <= self.px4_thrust <= 1.0:
            raise ValueError("px4_thrust: must lie in [0, 1]")
        if not 0.0 <= self.px4_roll_gain_per_s <= 10.0:
            raise ValueError("px4_roll_gain_per_s: must lie in [0, 10]")
        if not 0.1 <= self.px4_envelope_gain_per_s <= 20.0:
            raise ValueError(f"px4_envelope_gain_per_s: must lie in [0.1, 20], got {self.px4_envelope_gain_per_s}")
        if not 0.0 <= self.px4_stall_hysteresis_mps <= 20.0:
            raise ValueError(f"px4_stall_hysteresis_mps: must lie in [0, 20], got {self.px4_stall_hysteresis_mps}")
        if not 0.0 <= self.stall_margin_mps <= 50.0:
            raise ValueError(f"stall_margin_mps: must lie in [0, 50], got {self.stall_margin_mps}")


@dataclass(frozen=True)
class SigningConfig:
    key_file: str = ""  # "": no signing. A 32-byte raw key or a passphrase line (docs/real-autopilot.md)


@dataclass(frozen=True)
class AirframeConfig:
    # an rps-ident profile (relative to this config file); its model and the gains derived from
    # it (rps_gcs.airframe.rules) replace [predictor] V/T and [controller.spasm]; --set still wins
    profile: str = ""


@dataclass(frozen=True)
class GcsFile:
    station: GcsStation = field(default_factory=GcsStation)
    link: LinkDelays = field(default_factory=LinkDelays)  # the known delays (the paper's)
    predictor: PredictorConfig = field(default_factory=PredictorConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    pilot: PilotConfig = field(default_factory=PilotConfig)
    display: DisplayConfig = field(default_factory=DisplayConfig)
    adapter: AdapterConfig = field(default_factory=AdapterConfig)
    signing: SigningConfig = field(default_factory=SigningConfig)
    airframe: AirframeConfig = field(default_factory=AirframeConfig)


def _merge(base: dict, top: dict) -> dict:
    out = dict(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load_gcs_config(path: str | Path, overrides: list[str] = ()) -> GcsFile:
    """The file, then the airframe profile's derived settings, then ``--set`` overrides."""
    raw = load_toml(path)
    first = apply_overrides(raw, list(overrides))
    profile_ref = first.get("airframe", {}).get("profile", "") if isinstance(first.get("airframe"), dict) else ""
    if profile_ref:
        from rps_gcs.airframe import derive_settings, load_profile

        if not isinstance(profile_ref, str):
            raise ConfigError(path, "airframe.profile", f"expected a string, got {profile_ref!r}")
        ppath = Path(profile_ref)
        if not ppath.is_absolute():
            ppath = Path(path).parent / ppath
        if not ppath.is_file():
            raise ConfigError(path, "airframe.profile", f"no such profile file: {ppath}")
        raw = _merge(raw, derive_settings(load_profile(ppath)))
    return build(GcsFile, apply_overrides(raw, list(overrides)), path)
