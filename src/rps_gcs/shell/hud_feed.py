"""What the station knows at one instant, as one HUD frame (pure: a snapshot in, a frame out).

The HUD draws from the latest telemetry (attitude, airspeed, altitude, position: whatever the
autopilot sends: the emulator, ArduPlane and PX4 all send ATTITUDE, VFR_HUD and
LOCAL_POSITION_NED) and from the last control tick (the predicted gamma, the pilot's command,
the horizon used). Before the station engages there is no tick: the delayed marker and the
attitude are drawn with a NOT ENGAGED banner.
"""

from __future__ import annotations

import math
from typing import Callable

from rps_gcs.display.hud_geometry import LINK_CONVERGING, LINK_SUSPECT, LINK_TRUSTED, HudFrame, ned_to_enu
from rps_gcs.session.snapshot import StationSnapshot


def link_state(snap: StationSnapshot) -> str:
    """The link estimate's state as the badge shows it: suspect, converging (not measured yet:
    the configured delays stand) or trusted."""
    if snap.suspect or snap.link.suspect:
        return LINK_SUSPECT
    return LINK_TRUSTED if snap.link.valid else LINK_CONVERGING


def hud_frame(snap: StationSnapshot, failsafe_timeout_s: float) -> HudFrame | None:
    """The frame of ``snap``; None before the first sample (nothing to draw yet). The loss is the
    snapshot's (None until its window is full: rps_gcs.session.link). The station's alerts
    ("station overloaded", "link suspect") are drawn large on the HUD."""
    latest, v = snap.latest, snap.vehicle
    if latest is None:
        return None
    now_s = snap.t_s
    tick = snap.tick if snap.engaged else None
    silence = None if snap.last_arrival_s is None else max(now_s - snap.last_arrival_s, 0.0)
    age = max(now_s - latest.t_meas_s, 0.0)  # on the vehicle's clock, now: what the pilot's picture is worth
    pos = v.position_ned_m
    return HudFrame(
        t_s=now_s,
        gamma_delayed_rad=latest.theta_rad,
        pitch_rad=v.pitch_rad,
        roll_rad=v.roll_rad if v.roll_rad is not None else 0.0,
        gamma_pred_rad=tick.theta_pred_rad if tick is not None else None,
        gamma_cmd_rad=tick.raw_command_rad if tick is not None else None,
        n_y_g=latest.n_y_g,
        n_yc_g=snap.n_yc_g,
        airspeed_mps=v.airspeed_mps if v.airspeed_mps is not None else snap.speed_mps,
        altitude_m=v.altitude_m,
        rtt_s=snap.link.rtt_s if snap.link.valid else None,
        horizon_s=tick.horizon_s if tick is not None else 0.0,
        loss=snap.loss,
        age_s=age,
        silence_s=silence,
        failsafe_timeout_s=failsafe_timeout_s,
        age_bound_s=snap.age_bound_s,
        downlink_s=snap.link.downlink_s,
        link_state=link_state(snap),
        engaged=snap.engaged,
        failsafe=snap.failsafe,
        position_enu_m=tuple(ned_to_enu(pos)) if pos is not None else None,
        heading_rad=v.yaw_rad if math.isfinite(v.yaw_rad) else 0.0,
        speed_mps=snap.speed_mps,
        alerts=tuple(snap.alerts),
    )


class HudFeed:
    """The HUD's schedule and memory in rps-gcs: a frame every 1/rate_hz, drawn right after a
    control tick, once the command is out: in the slack before the next tick
    (docs/performance.md), from the station's snapshot then. ``draw`` takes each frame (the
    outputs' HUD)."""

    def __init__(self, rate_hz: float, failsafe_timeout_s: float, draw: Callable[[HudFrame], None]):
        self.rate_hz, self.failsafe_timeout_s, self.draw = rate_hz, failsafe_timeout_s, draw
        self.next_s = 0.0

    def due(self, now_s: float) -> bool:
        """Is a frame due at ``now_s``? Then the schedule moves on (a late frame is not made up for)."""
        if self.rate_hz <= 0 or now_s < self.next_s:
            return False
        nxt = self.next_s + 1.0 / self.rate_hz
        self.next_s = nxt if nxt > now_s else now_s + 1.0 / self.rate_hz
        return True

    def show(self, snap: StationSnapshot) -> None:
        """Draw the frame of ``snap`` (none before the first sample)."""
        frame = hud_frame(snap, self.failsafe_timeout_s)
        if frame is not None:
            self.draw(frame)

    def after_tick(self, now_s: float, snapshot: Callable[[float], StationSnapshot]) -> None:
        """After a control tick: the frame of ``snapshot(now_s)`` if one is due (taken only then)."""
        if self.due(now_s):
            self.show(snapshot(now_s))
