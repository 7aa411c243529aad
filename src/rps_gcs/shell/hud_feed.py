"""What the station knows at one instant, as one HUD frame (pure: values in, a frame out).

The HUD draws from the latest telemetry (attitude, airspeed, altitude, position: whatever the
autopilot sends: the emulator, ArduPlane and PX4 all send ATTITUDE, VFR_HUD and
LOCAL_POSITION_NED) and from the last control tick (the predicted gamma, the pilot's command,
the horizon used). Before the station engages there is no tick: the delayed marker and the
attitude are drawn with a NOT ENGAGED banner.
"""

from __future__ import annotations

import math
from typing import Callable

from rps_gcs.display.hud_geometry import HudFrame, ned_to_enu
from rps_gcs.station import LinkEstimate, StationTick, Telemetry


def hud_frame(now_s: float, latest: Telemetry | None, tick: StationTick | None, n_yc_g: float | None, ep,
              link_estimate: LinkEstimate, loss: float, last_arrival_s: float | None, failsafe_timeout_s: float,
              engaged: bool, failsafe: bool, speed_mps: float | None,
              alerts: tuple[str, ...] = ()) -> HudFrame | None:
    """The frame at ``now_s``; None before the first sample (nothing to draw yet). ``ep`` is
    the MAVLink endpoint (pitch, roll, yaw, airspeed, altitude, local position); ``loss`` None
    while no full 1 s window of arrivals exists; ``alerts``: the station's plain-word conditions
    ("station overloaded", "link suspect"), drawn large on the HUD."""
    if latest is None:
        return None
    silence = None if last_arrival_s is None else max(now_s - last_arrival_s, 0.0)
    age = max(now_s - latest.t_meas_s, 0.0)  # on the vehicle's clock, now: what the pilot's picture is worth
    pos = ep.position_ned_m
    return HudFrame(
        t_s=now_s,
        gamma_delayed_rad=latest.theta_rad,
        pitch_rad=ep.pitch_rad,
        roll_rad=ep.roll_rad if ep.roll_rad is not None else 0.0,
        gamma_pred_rad=tick.theta_pred_rad if tick is not None else None,
        gamma_cmd_rad=tick.raw_command_rad if tick is not None else None,
        n_y_g=latest.n_y_g,
        n_yc_g=n_yc_g,
        airspeed_mps=ep.airspeed_mps if ep.airspeed_mps is not None else speed_mps,
        altitude_m=ep.altitude_m,
        rtt_s=link_estimate.rtt_s if link_estimate.valid else None,
        horizon_s=tick.horizon_s if tick is not None else 0.0,
        loss=loss,
        age_s=age,
        silence_s=silence,
        failsafe_timeout_s=failsafe_timeout_s,
        engaged=engaged,
        failsafe=failsafe,
        position_enu_m=tuple(ned_to_enu(pos)) if pos is not None else None,
        heading_rad=ep.yaw_rad if math.isfinite(ep.yaw_rad) else 0.0,
        speed_mps=speed_mps,
        alerts=tuple(alerts),
    )


def no_alerts(now_s: float) -> tuple[str, ...]:
    return ()


class HudFeed:
    """The HUD's schedule and memory in rps-gcs: the last tick (what the markers show) and a
    frame every 1/rate_hz, drawn right after a control tick, once the command is out: in the
    slack before the next tick (docs/performance.md). ``parts`` are the process's station,
    endpoint, link monitor, engagement, intake and outputs, read at each frame."""

    def __init__(self, rate_hz: float, failsafe_timeout_s: float, station, ep, link, engagement, intake, outputs,
                 alerts: Callable[[float], tuple[str, ...]] = no_alerts):
        """``alerts``: station time [s] -> the conditions the pilot must see now (the station's
        health, wired by the process), asked once a frame."""
        self.rate_hz, self.failsafe_timeout_s = rate_hz, failsafe_timeout_s
        self.alerts = alerts
        self.first_sample_s: float | None = None  # when the loss window started to fill
        self.station, self.ep, self.link, self.engagement = station, ep, link, engagement
        self.intake, self.outputs = intake, outputs
        self.last_tick: StationTick | None = None
        self.last_n_yc: float | None = None
        self.next_s = 0.0

    def tick(self, tick: StationTick, n_yc_g: float) -> None:
        self.last_tick, self.last_n_yc = tick, n_yc_g

    def after_tick(self, now_s: float) -> None:
        """Draw a frame if one is due (a late frame is not made up for)."""
        if self.rate_hz <= 0 or now_s < self.next_s:
            return
        nxt = self.next_s + 1.0 / self.rate_hz
        self.next_s = nxt if nxt > now_s else now_s + 1.0 / self.rate_hz
        e, latest = self.engagement, self.station.latest
        if self.first_sample_s is None and latest is not None:
            self.first_sample_s = latest.t_arrival_s
        full_window = self.first_sample_s is not None and now_s - self.first_sample_s >= 1.0
        frame = hud_frame(now_s, latest, self.last_tick if e.engaged else None, self.last_n_yc,
                          self.ep, self.link.estimate, self.link.loss(now_s) if full_window else None,
                          self.link.last_arrival_s, self.failsafe_timeout_s, e.engaged, self.link.failsafe,
                          self.intake.speed_mps, self.alerts(now_s))
        if frame is not None:
            self.outputs.hud(frame)
