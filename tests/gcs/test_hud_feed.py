"""What the HUD is drawn from: the endpoint decodes the display's telemetry (ATTITUDE yaw,
VFR_HUD altitude, LOCAL_POSITION_NED position, as ArduPlane, PX4 and the emulator send them),
the vehicle's state keeps it, and hud_frame turns the station's snapshot into one frame."""

import dataclasses
import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.display.hud_geometry import LINK_CONVERGING, LINK_SUSPECT, LINK_TRUSTED, hud_scene
from rps_gcs.mavlink.endpoint import GcsEndpoint
from rps_gcs.mavlink.vehicle import VehicleState, observe_all
from rps_gcs.session.snapshot import StationSnapshot
from rps_gcs.shell.hud_feed import HudFeed, hud_frame
from rps_gcs.station import LinkEstimate, Telemetry
from tests.support.frames import frame, vehicle


def _frames(*encode):
    mav, cap = vehicle(1)
    return [frame(mav, cap, getattr(mav, fn)(*args)) for fn, args in encode]


def vehicle_with_telemetry(ep: GcsEndpoint | None = None) -> tuple[GcsEndpoint, VehicleState]:
    ep = ep or GcsEndpoint()
    events = [e for f in _frames(
        ("heartbeat_encode", (mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4)),
        ("attitude_encode", (1000, 0.1, 0.05, 1.2, 0, 0, 0)),
        ("vfr_hud_encode", (24.5, 25.0, 70, 55, 612.5, 1.5)),
        ("local_position_ned_encode", (1000, 120.0, -40.0, -95.0, 20.0, -5.0, -1.0))) for e in ep.receive(0.1, f)]
    return ep, observe_all(VehicleState(), events)


def snapshot(t_s=1.0, latest=None, link=LinkEstimate(True, 0.26, 0.25, 0.51), loss=0.0, last_arrival_s=None,
             engaged=False, alerts=()) -> StationSnapshot:
    _, v = vehicle_with_telemetry()
    return StationSnapshot(
        t_s=t_s, target_system=1, vehicle=v, latest=latest, latest_synced=True, speed_mps=25.0,
        phase="WAITING", engaged=engaged, tick=None, n_yc_g=None, link=link, loss=loss,
        last_arrival_s=last_arrival_s, flowing=True, clock=None, suspect="", failsafe=False, limits_known=True,
        alerts=alerts, age_bound_s=0.75)


def test_the_vehicle_state_keeps_attitude_air_data_and_position_for_the_display():
    _, v = vehicle_with_telemetry()
    assert (v.roll_rad, v.pitch_rad, v.yaw_rad) == pytest.approx((0.1, 0.05, 1.2))
    assert (v.airspeed_mps, v.altitude_m) == pytest.approx((24.5, 612.5))
    assert v.position_ned_m == pytest.approx((120.0, -40.0, -95.0))
    assert v.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA and v.system_status == 4


def test_hud_frame_before_and_after_engagement():
    assert hud_frame(snapshot(), 0.5) is None
    latest = Telemetry(0.75, 0.95, 0.04, 1.1)
    f = hud_frame(snapshot(latest=latest, last_arrival_s=0.95, loss=0.02), 0.5)
    assert f.gamma_pred_rad is None and not f.engaged  # drawn with a NOT ENGAGED banner
    assert f.age_s == pytest.approx(0.25) and f.silence_s == pytest.approx(0.05)
    assert f.rtt_s == 0.51 and f.altitude_m == 612.5 and f.airspeed_mps == 24.5
    assert f.position_enu_m == pytest.approx((-40.0, 120.0, 95.0))  # NED -> east, north, up
    assert f.heading_rad == pytest.approx(1.2) and f.n_y_g == 1.1
    invalid = LinkEstimate(False, 0.25, 0.25, float("nan"))
    assert hud_frame(snapshot(latest=latest, link=invalid, last_arrival_s=0.95), 0.5).rtt_s is None


def test_non_finite_altitude_and_position_keep_the_last_good_ones():
    ep, v = vehicle_with_telemetry()
    events = [e for f in _frames(("vfr_hud_encode", (24.0, 25.0, 70, 55, math.nan, 1.5)),
                                 ("local_position_ned_encode", (1100, math.nan, 0.0, 0.0, 20.0, 0.0, 0.0)))
              for e in ep.receive(0.2, f)]
    v = observe_all(v, events)
    assert v.altitude_m == 612.5 and v.position_ned_m == pytest.approx((120.0, -40.0, -95.0))


def _feed():
    """A HudFeed and the frames it draws."""
    frames = []
    return HudFeed(25.0, 0.5, frames.append), frames


def test_the_frame_carries_the_loss_the_age_bound_and_the_link_estimate_s_state():
    latest = Telemetry(0.75, 0.95, 0.04, 1.1)
    f = hud_frame(snapshot(latest=latest, loss=None, last_arrival_s=0.99), 0.5)
    assert f.loss is None and f.age_bound_s == 0.75 and f.downlink_s == 0.25
    assert f.link_state == LINK_TRUSTED and hud_scene(f).badge.level == "ok" and "loss —" in hud_scene(f).badge.text
    lossy = hud_frame(snapshot(latest=latest, loss=0.96, last_arrival_s=0.99), 0.5)
    assert hud_scene(lossy).badge.level == "lost"  # issue 31: it was green at "loss 96 %"
    converging = hud_frame(snapshot(latest=latest, link=LinkEstimate(False, 0.25, 0.25, math.nan),
                                    last_arrival_s=0.99), 0.5)
    assert converging.link_state == LINK_CONVERGING and hud_scene(converging).badge.level == "stale"
    suspect = LinkEstimate(True, 0.26, 0.25, 0.51, "downlink 0.90 s does not fit in the round trip 0.51 s")
    assert hud_frame(snapshot(latest=latest, link=suspect, last_arrival_s=0.99), 0.5).link_state == LINK_SUSPECT


def test_the_feed_takes_a_snapshot_only_when_a_frame_is_due():
    feed, frames = _feed()
    taken = []
    for k in range(10):  # 50 Hz ticks, 25 Hz frames
        feed.after_tick(0.02 * k, lambda now: taken.append(now) or snapshot(now, Telemetry(0.0, 0.0, 0.0, 1.0)))
    assert taken == pytest.approx([0.0, 0.04, 0.08, 0.12, 0.16]) and len(frames) == 5


def test_the_feed_draws_the_alerts_the_station_gives_and_the_badge_is_not_green():
    feed, frames = _feed()
    snap = snapshot(1.0, Telemetry(0.75, 0.95, 0.04, 1.1), last_arrival_s=1.0, alerts=("station overloaded",))
    feed.after_tick(1.0, lambda now: dataclasses.replace(snap, t_s=now))
    assert frames[-1].alerts == ("station overloaded",)
    sc = hud_scene(frames[-1])
    assert sc.alerts == ["STATION OVERLOADED"] and sc.badge.level != "ok"
