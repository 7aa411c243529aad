"""The HUD and 3D-view geometry (pure functions, no rerun): where things are drawn."""

import math

import numpy as np
import pytest

from rps_gcs.display import hud_geometry as hg


def test_level_flight_horizon_is_horizontal_and_pitch_moves_it_down():
    level = hg.horizon(0.0, 0.0)[0]
    assert level[:, 1] == pytest.approx([0.0, 0.0])
    assert level[:, 0] == pytest.approx([-hg.PITCH_WINDOW, hg.PITCH_WINDOW])  # clipped to the window
    nose_up = hg.horizon(math.radians(5.0), 0.0)[0]
    assert nose_up[:, 1] == pytest.approx([5.0, 5.0])  # screen y is down: 5° below the boresight


def test_right_bank_lifts_the_right_end_of_the_horizon():
    seg = hg.horizon(0.0, math.radians(20.0))[0]
    right = seg[np.argmax(seg[:, 0])]
    left = seg[np.argmin(seg[:, 0])]
    assert right[1] < 0.0 < left[1]  # screen y down: the right end is higher
    slope = (right[1] - left[1]) / (right[0] - left[0])
    assert slope == pytest.approx(-math.tan(math.radians(20.0)))


def test_horizon_out_of_view_at_steep_pitch():
    assert hg.horizon(math.radians(40.0), 0.0).shape == (0, 2, 2)


def test_clip_keeps_inside_drops_outside_and_cuts_crossing():
    seg = hg.clip_segment(np.array([-30.0, 0.0]), np.array([30.0, 0.0]), half=10.0)
    np.testing.assert_allclose(seg, [[-10.0, 0.0], [10.0, 0.0]])
    assert hg.clip_segment(np.array([-30.0, 20.0]), np.array([30.0, 20.0]), half=10.0) is None
    inside = hg.clip_segment(np.array([1.0, 2.0]), np.array([3.0, 4.0]), half=10.0)
    np.testing.assert_allclose(inside, [[1.0, 2.0], [3.0, 4.0]])


def test_pitch_ladder_rungs_every_step_dashed_below_the_horizon():
    segs, elev = hg.pitch_ladder(0.0, 0.0)
    assert segs.shape[1:] == (2, 2) and len(segs) == len(elev)
    ys = sorted(set(np.round(segs[:, 0, 1], 6)))
    # level: rungs at ±5, ±10 (±15 is on the window's edge) deg, screen y = -elevation
    assert {-10.0, -5.0, 5.0, 10.0} <= set(ys)
    above = np.sum(np.isclose(elev, 5.0))
    below = np.sum(np.isclose(elev, -5.0))
    assert above == 2 and below == 4  # solid: one piece a side; dashed: two a side
    assert np.all(np.abs(segs) <= hg.PITCH_WINDOW + 1e-9)
    labels_p, labels_t = hg.ladder_labels(0.0, 0.0)
    assert "+10" in labels_t and "-10" in labels_t


def test_markers_sit_at_their_gamma_and_differ():
    pitch = math.radians(4.0)
    d = hg.elevation_point(2.0, pitch, 0.0)
    q = hg.elevation_point(6.0, pitch, 0.0)
    assert d == pytest.approx([0.0, 2.0])  # 2° below the boresight (pitch 4°, gamma 2°)
    assert q == pytest.approx([0.0, -2.0])
    delayed, quick = hg.delayed_marker(d, 0.0), hg.quickened_marker(q, 0.0)
    assert len(delayed) != len(quick)  # different symbols: circle+wings+fin vs diamond+cross
    assert np.allclose(np.mean(delayed[0][:-1], axis=0), d)  # the circle is centred on gamma
    assert np.allclose(np.mean(quick[0][:-1], axis=0), q)


def test_scene_draws_both_markers_with_their_colours_and_the_caret():
    f = hg.HudFrame(1.0, math.radians(2.0), pitch_rad=math.radians(4.0), gamma_pred_rad=math.radians(6.0),
                    gamma_cmd_rad=math.radians(8.0), n_y_g=1.5, n_yc_g=2.0, airspeed_mps=246.0, altitude_m=8000.0,
                    rtt_s=0.5, horizon_s=0.5, silence_s=0.0, engaged=True, link_state=hg.LINK_TRUSTED)
    sc = hg.hud_scene(f)
    assert hg.HUD_STYLES["fpm/delayed"][0] == hg.DELAYED_COLOR != hg.HUD_STYLES["fpm/quickened"][0]
    assert hg.HUD_STYLES["fpm/quickened"][1] > hg.HUD_STYLES["fpm/delayed"][1]  # drawn thicker
    assert set(sc.strips) == set(hg.HUD_STYLES)
    assert all(v.ndim == 3 and v.shape[1:] == (2, 2) for v in sc.strips.values())
    assert sc.quickened_center == pytest.approx([0.0, -2.0])
    assert sc.delayed_center == pytest.approx([0.0, 2.0])
    caret_tip = sc.strips["command"][0][1]  # the end of the caret's first edge is its tip
    assert caret_tip[1] == pytest.approx(-4.0)
    assert "246 m/s" in sc.label_texts and "8000 m" in sc.label_texts
    assert sc.banner is None and sc.badge.level == "ok"
    no_pred = hg.hud_scene(hg.HudFrame(1.0, 0.0))
    assert len(no_pred.strips["fpm/quickened"]) == 0 and no_pred.banner[0] == "NOT ENGAGED"


def test_tape_centres_the_value_and_labels_majors():
    segs, pos, txt = hg.tape(246.0, -21.0, 5.0, 2)
    ticks = segs[1:]
    ys = ticks[:, 0, 1]
    # 250 m/s is 4 m/s above 246: 0.8 of a 2-unit step up (screen y negative)
    assert ys[np.argmin(np.abs(ys + 1.6))] == pytest.approx(-1.6)
    assert "240" in txt and "260" in txt and "250" not in txt  # 250 at -1.6: under the value box
    _, _, txt = hg.tape(243.0, -21.0, 5.0, 2)
    assert "250" in txt and "240" not in txt  # 1.2 units from the middle: under the value box
    assert np.all(np.abs(ys) <= hg.TAPE_HALF_HEIGHT)


def test_g_meter_scale_and_pointers():
    assert hg.g_meter_y(-2.0) == pytest.approx(hg.TAPE_HALF_HEIGHT)
    assert hg.g_meter_y(6.0) == pytest.approx(-hg.TAPE_HALF_HEIGHT)
    assert hg.g_meter_y(99.0) == hg.g_meter_y(6.0)  # clamped
    tri = hg.g_pointer(1.0)
    assert tri[0, 1] == pytest.approx(hg.g_meter_y(1.0))


def _link(**kw) -> hg.HudFrame:
    """A frame of a 0.5 s round trip flown well (measured, 2 % lost, the newest sample 0.27 s old),
    changed by ``kw``."""
    base = dict(rtt_s=0.5, horizon_s=0.5, loss=0.02, age_s=0.27, silence_s=0.01, failsafe_timeout_s=0.5,
                age_bound_s=0.75, downlink_s=0.25, link_state=hg.LINK_TRUSTED, engaged=True)
    return hg.HudFrame(1.0, 0.0, **{**base, **kw})


@pytest.mark.parametrize("silence,failsafe,level", [(0.01, False, "ok"), (0.2, False, "stale"),
                                                    (0.6, False, "lost"), (0.01, True, "lost"),
                                                    (None, False, "lost")])
def test_link_badge_turns_amber_then_red_with_staleness(silence, failsafe, level):
    b = hg.link_badge(_link(silence_s=silence, failsafe=failsafe))
    assert b.level == level
    assert b.color == {"ok": hg.GREEN, "stale": hg.AMBER, "lost": hg.RED}[level]
    assert "RTT 0.50 s" in b.text and "loss 2 %" in b.text


def test_banner_failsafe_over_not_engaged():
    assert hg.banner(False, True)[0] == "FAILSAFE"
    assert hg.banner(False, False)[0] == "NOT ENGAGED"
    assert hg.banner(True, False) is None


def test_as_segments_keeps_every_edge():
    segs = hg.as_segments([np.array([[0, 0], [1, 0], [1, 1]]), np.array([[5, 5], [6, 6]])])
    assert segs.shape == (3, 2, 2)
    np.testing.assert_array_equal(segs[1], [[1, 0], [1, 1]])
    assert hg.as_segments([]).shape == (0, 2, 2)


def test_predicted_path_ends_at_the_predicted_gamma_after_the_horizon():
    p0 = np.array([0.0, 0.0, 1000.0])
    path = hg.predicted_path(p0, 100.0, 0.0, 0.0, 0.2, 1.0, n=50)
    assert path[0] == pytest.approx(p0)
    assert np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)) == pytest.approx(100.0)  # 100 m/s for 1 s
    assert path[-1][2] - p0[2] == pytest.approx(100.0 * (1 - math.cos(0.2)) / 0.2, rel=1e-3)  # ∫ V sin(0.2 t) dt
    assert path[-1][1] > 99.0 and abs(path[-1][0]) < 1e-9  # heading north: y grows


def test_quaternion_points_the_nose_along_heading_and_pitch():
    q = hg.body_to_enu_quaternion(math.radians(90.0), math.radians(10.0), 0.0)  # east, 10° nose up
    nose = hg.rotate(q, np.array([[1.0, 0.0, 0.0]]))[0]
    assert nose == pytest.approx([math.cos(math.radians(10)), 0.0, math.sin(math.radians(10))], abs=1e-12)
    q = hg.body_to_enu_quaternion(0.0, 0.0, math.radians(30.0))  # north, right wing down
    left_wing = hg.rotate(q, np.array([[0.0, 1.0, 0.0]]))[0]
    assert left_wing[2] > 0.0  # the left wing comes up


def test_world_scene_needs_position_and_puts_the_vehicle_ahead_of_the_ghost():
    assert hg.world_scene(hg.HudFrame(0.0, 0.0)) is None
    f = hg.HudFrame(0.0, 0.0, gamma_pred_rad=0.1, horizon_s=0.5, age_s=0.25, position_enu_m=(0.0, 0.0, 8000.0),
                    speed_mps=246.0)
    w = hg.world_scene(f)
    assert w.delayed_pose[0] == pytest.approx([0.0, 0.0, 8000.0])
    assert w.predicted_pose[0][1] == pytest.approx(0.5 * 246.0, rel=1e-2)
    assert 0.0 < w.predicted_now[1] < w.predicted_pose[0][1]
    assert w.reference_path[0] == pytest.approx(w.predicted_path[-1])


def test_track_is_bounded_and_decimated():
    tr = hg.Track(every_s=1.0, keep=3)
    added = [tr.add(t * 0.5, (t, 0.0, 0.0)) for t in range(20)]
    assert sum(added) == 10
    assert len(tr.points()) == 3


def test_markers_out_of_view_are_caged_at_the_window_edge():
    f = hg.HudFrame(1.0, 0.0, pitch_rad=0.0, gamma_pred_rad=0.0, gamma_cmd_rad=math.radians(30.0))
    sc = hg.hud_scene(f)
    tip = sc.strips["command"][0][1]
    assert -hg.PITCH_WINDOW <= tip[1] < -hg.PITCH_WINDOW + 2.0  # pinned at the top of the window


# ---- alerts and the link badge's colour (issues 26, 31) ---------------------------------------

@pytest.mark.parametrize("change, level", [
    ({}, "ok"),  # a fresh, measured link losing little: green
    ({"alerts": ("station overloaded",)}, "stale"),  # any alert: never green
    ({"loss": 0.96}, "lost"),  # issue 31: it was green with "loss 96 %"
    ({"loss": hg.LOSS_RED}, "lost"),
    ({"loss": 0.25}, "stale"),  # a fifth of the samples missing
    ({"loss": hg.LOSS_AMBER - 0.01}, "ok"),
    ({"loss": None}, "ok"),  # no full loss window yet: it counts for nothing
    ({"age_s": 0.25 + hg.LATE_AMBER * 0.5 + 0.01}, "stale"),  # late by a quarter of the failsafe timeout
    ({"age_s": 0.8}, "lost"),  # older than the station flies (station.max_sample_age_s 0.75 s)
    ({"age_s": math.inf}, "lost"),
    ({"age_s": 1.1, "downlink_s": 1.0, "age_bound_s": 1.5}, "ok"),  # a long link's usual age is not stale
    ({"link_state": hg.LINK_CONVERGING, "rtt_s": None}, "stale"),  # before TIMESYNC: the configured delays
    ({"link_state": hg.LINK_SUSPECT}, "stale"),
])
def test_the_link_badge_is_green_only_for_a_fresh_measured_link_losing_little(change, level):
    b = hg.link_badge(_link(**change))
    assert b.level == level
    assert b.color == {"ok": hg.GREEN, "stale": hg.AMBER, "lost": hg.RED}[level]


def test_loss_is_shown_only_once_its_window_is_full_and_the_link_state_until_it_is_trusted():
    assert "loss — " in hg.link_badge(_link(loss=None)).text
    assert "loss 96 %" in hg.link_badge(_link(loss=0.96)).text
    converging = hg.link_badge(_link(link_state=hg.LINK_CONVERGING, rtt_s=None)).text
    assert converging.startswith("RTT — ") and converging.endswith("link converging")
    assert "link" not in hg.link_badge(_link()).text.split("age")[1]


def test_alerts_are_drawn_large_and_red_and_the_frame_clock_with_a_wall_time():
    f = hg.HudFrame(1.0, 0.05, pitch_rad=0.05, engaged=True, silence_s=0.01, age_s=0.3,
                    alerts=("station overloaded", "link suspect"), wall_s=3600.0 * 14 + 60 * 35 + 21.47)
    sc = hg.hud_scene(f)
    assert sc.alerts == ["STATION OVERLOADED", "LINK SUSPECT"]
    assert sc.badge.level != "ok"
    assert "made 14:35:21.4 UTC" in sc.label_texts
    assert hg.alert_positions(2).shape == (2, 2)
    assert "made" not in " ".join(hg.hud_scene(hg.HudFrame(1.0, 0.05)).label_texts)  # a simulation's frame: no clock


def test_timecode_round_trips_every_value_it_can_hold():
    for v in (0, 1, 12345, (1 << hg.TIMECODE_BITS) - 1):
        assert hg.timecode_from_bits(hg.timecode_bits(v)) == v
    cols = hg.timecode_colors(12.345)
    assert len(cols) == len(hg.timecode_positions()) == hg.TIMECODE_BITS + hg.TIMECODE_CHECK_BITS + 2
    assert tuple(cols[0]) == tuple(cols[-1]) == hg.TIMECODE_END
