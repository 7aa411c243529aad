"""What the HUD is drawn from: the endpoint keeps the display's telemetry (ATTITUDE yaw,
VFR_HUD altitude, LOCAL_POSITION_NED position, as ArduPlane, PX4 and the emulator send them)
and hud_frame turns the station's state into one frame."""

import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.mavlink.endpoint import GcsEndpoint
from rps_gcs.shell.hud_feed import hud_frame
from rps_gcs.station import LinkEstimate, Telemetry
from test_manual_and_endpoint import frame, vehicle  # the same vehicle-side framing


def _frames(*encode):
    mav, cap = vehicle(1)
    return [frame(mav, cap, getattr(mav, fn)(*args)) for fn, args in encode]


def endpoint_with_telemetry() -> GcsEndpoint:
    ep = GcsEndpoint()
    for f in _frames(("heartbeat_encode", (mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4)),
                     ("attitude_encode", (1000, 0.1, 0.05, 1.2, 0, 0, 0)),
                     ("vfr_hud_encode", (24.5, 25.0, 70, 55, 612.5, 1.5)),
                     ("local_position_ned_encode", (1000, 120.0, -40.0, -95.0, 20.0, -5.0, -1.0))):
        ep.receive(0.1, f)
    return ep


def test_endpoint_keeps_attitude_air_data_and_position_for_the_display():
    ep = endpoint_with_telemetry()
    assert (ep.roll_rad, ep.pitch_rad, ep.yaw_rad) == pytest.approx((0.1, 0.05, 1.2))
    assert (ep.airspeed_mps, ep.altitude_m) == pytest.approx((24.5, 612.5))
    assert ep.position_ned_m == pytest.approx((120.0, -40.0, -95.0))


def test_hud_frame_before_and_after_engagement():
    ep = endpoint_with_telemetry()
    est = LinkEstimate(True, 0.26, 0.25, 0.51)
    assert hud_frame(1.0, None, None, None, ep, est, 0.0, None, 0.5, False, False, 25.0) is None
    latest = Telemetry(0.75, 0.95, 0.04, 1.1)
    f = hud_frame(1.0, latest, None, None, ep, est, 0.02, 0.95, 0.5, False, False, 25.0)
    assert f.gamma_pred_rad is None and not f.engaged  # drawn with a NOT ENGAGED banner
    assert f.age_s == pytest.approx(0.25) and f.silence_s == pytest.approx(0.05)
    assert f.rtt_s == 0.51 and f.altitude_m == 612.5 and f.airspeed_mps == 24.5
    assert f.position_enu_m == pytest.approx((-40.0, 120.0, 95.0))  # NED -> east, north, up
    assert f.heading_rad == pytest.approx(1.2) and f.n_y_g == 1.1
    invalid = LinkEstimate(False, 0.25, 0.25, float("nan"))
    assert hud_frame(1.0, latest, None, None, ep, invalid, 0.0, 0.95, 0.5, False, False, 25.0).rtt_s is None


def test_non_finite_altitude_and_position_keep_the_last_good_ones():
    ep = endpoint_with_telemetry()
    for f in _frames(("vfr_hud_encode", (24.0, 25.0, 70, 55, math.nan, 1.5)),
                     ("local_position_ned_encode", (1100, math.nan, 0.0, 0.0, 20.0, 0.0, 0.0))):
        ep.receive(0.2, f)
    assert ep.altitude_m == 612.5 and ep.position_ned_m == pytest.approx((120.0, -40.0, -95.0))


class _Stub:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def _feed(alerts=None):
    """A HudFeed over stand-ins for the process's parts, its frames collected."""
    from rps_gcs.shell.hud_feed import HudFeed

    frames = []
    link = _Stub(estimate=LinkEstimate(True, 0.26, 0.25, 0.51), loss=lambda now: 0.3, last_arrival_s=None,
                 failsafe=False)
    station = _Stub(latest=None)
    kw = {} if alerts is None else {"alerts": alerts}
    feed = HudFeed(25.0, 0.5, station, endpoint_with_telemetry(), link, _Stub(engaged=False), _Stub(speed_mps=25.0),
                   _Stub(hud=frames.append), **kw)
    return feed, station, link, frames


def test_the_feed_shows_loss_only_once_a_full_second_of_arrivals_exists():
    feed, station, link, frames = _feed()
    station.latest = Telemetry(0.75, 0.95, 0.04, 1.1)
    for k in range(60):  # 50 Hz ticks for 1.2 s from the first sample
        t = 0.95 + 0.02 * k
        link.last_arrival_s = t
        feed.after_tick(t)
    early = [f for f in frames if f.t_s < 1.9]
    late = [f for f in frames if f.t_s >= 1.96]
    assert early and all(f.loss is None for f in early)
    assert late and all(f.loss == 0.3 for f in late)
    assert all(f.alerts == () for f in frames)  # no alerts callable: none


def test_the_feed_draws_the_alerts_the_station_gives_and_the_badge_is_not_green():
    from rps_gcs.display.hud_geometry import hud_scene

    asked = []
    feed, station, link, frames = _feed(alerts=lambda now: asked.append(now) or ("station overloaded",))
    station.latest = Telemetry(0.75, 0.95, 0.04, 1.1)
    link.loss = lambda now: 0.0
    link.last_arrival_s = 1.0
    feed.after_tick(1.0)
    assert asked == [1.0] and frames[-1].alerts == ("station overloaded",)
    sc = hud_scene(frames[-1])
    assert sc.alerts == ["STATION OVERLOADED"] and sc.badge.level != "ok"
