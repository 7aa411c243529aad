"""Write a SimResult as a Rerun recording through the station's display module."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rps_gcs.display.hud_geometry import LINK_TRUSTED, HudFrame
from rps_gcs.display.rerun_display import DEG, Display


def hud_frames(r, hud_rate_hz: float) -> list[HudFrame]:
    """The HUD as the station would have drawn it, every 1/hud_rate_hz: the markers from the
    ticks, the attitude, air data and position of the sample the station had (the truth one
    telemetry age back: the lockstep link is a fixed delay, the track integrated from V, γ)."""
    t = r.array("t_s")
    if len(t) < 2 or hud_rate_hz <= 0:
        return []
    dt = float(t[1] - t[0])
    every = max(int(round(1.0 / (hud_rate_hz * dt))), 1)
    V, gamma = r.truth_array("V_mps"), r.truth_array("gamma_rad")
    north = np.concatenate([[0.0], np.cumsum(V[:-1] * np.cos(gamma[:-1]) * dt)])
    H = r.truth_array("H_m")
    f = r.config.file
    frames = []
    for i in range(0, len(r.ticks), every):
        k = r.ticks[i]
        j = min(max(i - int(round(k.telemetry_age_s / dt)), 0), len(r.truth) - 1)
        s = r.truth[j]
        frames.append(HudFrame(
            t_s=k.t_s, gamma_delayed_rad=k.theta_delayed_rad, pitch_rad=s.pitch_rad, gamma_pred_rad=k.theta_pred_rad,
            gamma_cmd_rad=k.raw_command_rad, n_y_g=k.n_y_delayed_g + 1.0, n_yc_g=k.u_g + 1.0, airspeed_mps=s.V_mps,
            altitude_m=s.H_m, rtt_s=f.link.uplink_delay_s + f.link.downlink_delay_s, horizon_s=k.horizon_s,
            age_s=k.telemetry_age_s, silence_s=0.0, engaged=True, downlink_s=f.link.downlink_delay_s,
            link_state=LINK_TRUSTED,  # the lockstep station is given its link: no TIMESYNC to converge
            position_enu_m=(0.0, float(north[j]), float(H[j])), speed_mps=s.V_mps))
    return frames


def write_rrd(r, path: Path, hud_rate_hz: float = 25.0) -> None:
    t = r.array("t_s")
    up = r.config.file.link.uplink_delay_s
    down = r.config.file.link.downlink_delay_s
    with Display(path, application_id="rps-sim", recording_id=f"sim-{r.config.file.name}") as d:
        cols = {
            "fpa/ref": r.array("theta_ref_rad") * DEG,
            "fpa/delayed": r.array("theta_delayed_rad") * DEG,
            "fpa/predicted": r.array("theta_pred_rad") * DEG,
            "fpa/truth": r.truth_array("gamma_rad") * DEG,
            "ny/delayed": r.array("n_y_delayed_g"),
            "ny/predicted": r.array("n_y_pred_g"),
            "ny/truth": r.truth_array("n_y_g") - 1.0,
            "ctrl/s": r.array("s"),
            "ctrl/lambda_hat": r.array("lambda_hat"),
            "ctrl/n_yc": r.array("u_g") + 1.0,
            "link/uplink_s": np.full_like(t, up),
            "link/downlink_s": np.full_like(t, down),
            "link/telemetry_age_s": r.array("telemetry_age_s"),
        }
        for path_, values in cols.items():
            d.log_columns(path_, t, values)
        d.log_event(0.0, f"lockstep simulation {r.config.file.name}: {r.config.file.controller.kind} / "
                         f"{r.config.file.predictor.kind}, uplink {up} s, downlink {down} s")
        if r.stopped_early:
            d.log_event(float(t[-1]), f"simulation stopped: {r.stopped_early}", level="ERROR")
        d.log_hud_series(hud_frames(r, hud_rate_hz))
