"""configs/gcs.toml: the ground-station process's configuration."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from rps_gcs.config_base import ConfigError, apply_overrides, blame, build, load_toml
from rps_gcs.config_base import ConfigModel
from rps_gcs.config.schema import ControllerConfig, LinkDelays, PredictorConfig, ReferenceConfig
from rps_gcs.control.speed_hold import SpeedHoldParams
from rps_gcs.pilot.model import PilotModelParams

MEMORY_LIMIT = r"^\d+(\.\d+)?\s*(B|KB|MB|GB|KiB|MiB|GiB|%)$"


class GcsStation(ConfigModel):
    control_rate_hz: float = Field(50.0, ge=1.0, le=500.0)
    sysid: int = Field(255, ge=1, le=255, description="the station's MAVLink system id")
    compid: int = Field(190, ge=0, le=255, description="the station's MAVLink component id")
    target_system: int = Field(0, ge=0, le=255, description="0: follow the first autopilot heard")
    telemetry_rate_hz: float = Field(50.0, ge=1.0, le=500.0, description="the rate asked of the autopilot's streams")
    heartbeat_hz: float = Field(1.0, ge=0.1, le=50.0)
    timesync_hz: float = Field(2.0, ge=0.1, le=50.0)
    failsafe_timeout_s: float = Field(0.5, ge=0.05, le=30.0, description="no fresh telemetry for this long: failsafe")
    max_sample_age_s: float | None = Field(
        None, gt=0, le=60.0,
        description="a sample older than this never drives a command (treated as telemetry loss); unset: the "
                    "expected downlink plus failsafe_timeout_s (sample_age_bound_s)")
    profile_duration_s: float = Field(30.0, gt=0, le=86400.0,
                                      description="after this the pilot's profile ends (metrics window)")


def sample_age_bound_s(cfg: "GcsFile") -> float:
    """The oldest sample the station flies (station.max_sample_age_s, or its default).

    The default is the expected downlink plus the failsafe timeout: a sample older than that
    carries no newer information than silence for the failsafe timeout would, so it is treated as
    that silence. The expected downlink is link.downlink_delay_s with the known horizon; with the
    measured one the configured delays are only a fallback, and the bound is half the longest
    horizon the predictor may fly (predictor.max_horizon_s)."""
    st = cfg.station
    if st.max_sample_age_s is not None:
        return st.max_sample_age_s
    expected = (cfg.link.downlink_delay_s if cfg.predictor.horizon == "known"
                else 0.5 * cfg.predictor.max_horizon_s)
    return expected + st.failsafe_timeout_s


class GcsLink(LinkDelays):
    """The known delays (the paper's) and, for a slow link (a telemetry radio), its bytes/s."""

    # rps_gcs.session.budget: the telemetry rate asked of the vehicle is the highest that fits
    bandwidth_Bps: float | None = Field(
        None, gt=0, le=1e9, description="the link's bytes/s each way; unset: a serial device's baud / 10 "
                                        "(8N1), else not limited (docs/serial.md)")
    telemetry_share: float = Field(0.75, gt=0, le=1.0,
                                   description="of bandwidth_Bps the requested telemetry streams may use (the rest: "
                                               "heartbeats, TIMESYNC, parameters, the autopilot's other streams)")


class PilotConfig(ConfigModel):
    source: Literal["profile", "manual_control", "model"] = Field(
        "profile", description="model: a crossover pilot model flies the profile as its task (rps_gcs.pilot.model)")
    # MANUAL_CONTROL.x = -1000 (stick back, nose up) maps to +stick_full_scale_rad
    stick_full_scale_rad: float = Field(0.35, gt=0, le=1.2,
                                        description="the command at full stick back (MANUAL_CONTROL.x = -1000)")
    model: PilotModelParams = Field(default_factory=PilotModelParams)


class DisplayConfig(ConfigModel):
    viewer: Literal["none", "spawn", "web"] = "none"
    memory_limit: str = Field("1GB", pattern=MEMORY_LIMIT, description="a size like '1GB', '512MiB' or '75%'")
    web_port: int = Field(9090, ge=1, le=65535)
    grpc_port: int = Field(9876, ge=1, le=65535)
    layout: Literal["pilot", "hud", "engineer", "both"] = Field("both", description="the blueprint (--display)")
    hud_rate_hz: float = Field(25.0, ge=0.0, le=500.0,
                               description="HUD and 3D-view redraws per second, 0: none (docs/performance.md)")
    record_hud_rate_hz: float = Field(2.0, ge=0.0, le=500.0,
                                      description="HUD and 3D-view frames kept in run.rrd per second (the scalars "
                                                  "are kept at the control rate), 0: none")


class AdapterConfig(ConfigModel):
    """Which autopilot protocol to speak (rps_gcs.adapters) and whether to take control."""

    kind: Literal["auto", "rps", "ardupilot", "px4"] = Field("auto", description="auto: from HEARTBEAT.autopilot")
    engage: bool = Field(False, description="send the mode change (GUIDED / OFFBOARD) and hand back on exit")
    pitch_max_deg: float = Field(20.0, gt=0, le=90.0, description="ardupilot: keep within PTCH_LIM_MAX_DEG")
    pitch_min_deg: float = Field(-25.0, ge=-90.0, lt=0, description="ardupilot: keep within PTCH_LIM_MIN_DEG")
    max_lead_deg: float = Field(15.0, gt=0, le=90.0,
                                description="ardupilot: the command stays this close to the measured pitch")
    px4_thrust: float = Field(0.6, ge=0, le=1.0, description="px4: the constant thrust 0..1 (px4_throttle = constant)")
    px4_command: Literal["rates", "attitude"] = Field(
        "rates", description="px4: rates = body rates (mask 0x80); attitude = a pitch angle, wings level "
                             "(mask 0x07, fw_att_control flies it), as for ArduPlane")
    px4_roll_gain_per_s: float = Field(1.0, ge=0, le=10.0, description="px4: roll-rate demand per rad of bank")
    # ardupilot: "station" flies the airspeed through SET_ATTITUDE_TARGET.thrust (speed_hold);
    # "autopilot" leaves throttle to TECS, which holds altitude and bleeds airspeed in a climb
    throttle: Literal["station", "autopilot"] = Field(
        "station", description="ardupilot: station = thrust from [adapter.speed_hold]; autopilot = TECS")
    # where V_trim and the trim thrust come from: the autopilot's AIRSPEED_CRUISE and
    # TRIM_THROTTLE, or [adapter.speed_hold] (an airframe profile sets it to "config")
    speed_hold_trim: Literal["autopilot", "config"] = Field(
        "autopilot", description="where V_trim and the trim thrust come from")
    speed_hold: SpeedHoldParams = Field(default_factory=SpeedHoldParams)
    # ardupilot: read PTCH_LIM_*_DEG, ROLL_LIMIT_DEG, AIRSPEED_MIN before engaging; refuse without them
    require_autopilot_limits: bool = Field(True, description="read the autopilot's limits before engaging; "
                                                             "refuse without them")
    stall_margin_mps: float = Field(2.0, ge=0, le=50.0, description="stall protection below AIRSPEED_MIN + this")
    # px4 (OFFBOARD body rates): "station" flies the airspeed through SET_ATTITUDE_TARGET.thrust
    # ([adapter.speed_hold], trims per speed_hold_trim from FW_AIRSPD_TRIM / FW_THR_TRIM; the
    # pitch_*_deg bounds, stall_margin_mps and require_autopilot_limits apply with FW_P_LIM_*,
    # FW_AIRSPD_MIN); "constant" sends px4_thrust (nothing else holds the speed in rate offboard)
    px4_throttle: Literal["station", "constant"] = Field(
        "station", description="px4: station = thrust from [adapter.speed_hold]; constant = px4_thrust")
    px4_envelope_gain_per_s: float = Field(2.0, ge=0.1, le=20.0,
                                           description="px4: |q| <= this * the pitch margin left to FW_P_LIM_*")
    px4_stall_hysteresis_mps: float = Field(1.5, ge=0, le=20.0,
                                            description="px4: stall protection ends this far above its guard")


class SigningConfig(ConfigModel):
    key_file: str = Field("", description="'': no signing. A 32-byte raw key or a passphrase line "
                                          "(docs/real-autopilot.md)")


class AirframeConfig(ConfigModel):
    # an rps-ident profile (relative to this config file); its model and the gains derived from
    # it (rps_gcs.airframe.rules) replace [predictor] V/T, [controller.spasm] and [controller.dsmc];
    # --set still wins
    profile: str = Field("", description="an rps-ident profile, relative to this file; replaces [predictor] V/T "
                                         "and [controller.spasm] / [controller.dsmc]")


class GcsFile(ConfigModel):
    """A ground-station config file (configs/gcs*.toml)."""

    station: GcsStation = Field(default_factory=GcsStation)
    link: GcsLink = Field(default_factory=GcsLink, description="the known delays (the paper's), the link's bytes/s")
    predictor: PredictorConfig = Field(default_factory=PredictorConfig)
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    reference: ReferenceConfig = Field(default_factory=ReferenceConfig)
    pilot: PilotConfig = Field(default_factory=PilotConfig)
    display: DisplayConfig = Field(default_factory=DisplayConfig)
    adapter: AdapterConfig = Field(default_factory=AdapterConfig)
    signing: SigningConfig = Field(default_factory=SigningConfig)
    airframe: AirframeConfig = Field(default_factory=AirframeConfig)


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
            raise ConfigError(blame("airframe.profile", path, overrides), "airframe.profile",
                              f"expected a string, got {profile_ref!r}")
        ppath = Path(profile_ref)
        if not ppath.is_absolute():
            ppath = Path(path).parent / ppath
        if not ppath.is_file():
            raise ConfigError(blame("airframe.profile", path, overrides), "airframe.profile",
                              f"no such profile file: {ppath}")
        raw = _merge(raw, derive_settings(load_profile(ppath)))
    cfg = build(GcsFile, apply_overrides(raw, list(overrides)), path, overrides=overrides)
    if profile_ref and cfg.controller.kind == "lqr":
        who = blame("controller.kind", None, overrides) or blame("airframe.profile", path, overrides)
        raise ConfigError(who, "controller.kind", "lqr with an airframe.profile: the airframe rule "
                          "(rps_gcs.airframe.rules) scales spasm and dsmc, not LQR weights; fly one of those, "
                          "or drop airframe.profile and set [predictor] and [controller.lqr] for this airframe")
    return cfg
