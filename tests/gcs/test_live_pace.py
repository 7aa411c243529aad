"""The live picture's pace: frames dropped, never queued; the rate halves when the station falls
behind and creeps back when it is calm; a slow drain into the viewer's server says 'lagging'."""

import pytest

from rps_gcs.display.pace import LivePace


def frames_sent(pace: LivePace, t0: float, t1: float, step: float = 0.02) -> int:
    n, k = 0, 0
    while t0 + k * step < t1:
        n += pace.due(t0 + k * step)
        k += 1
    return n


def test_frames_not_due_are_dropped_at_the_set_rate():
    pace = LivePace(10.0)
    assert frames_sent(pace, 0.0, 10.0) == pytest.approx(100, abs=2)  # 500 offered at 50 Hz
    assert pace.dropped == pytest.approx(400, abs=2)


def test_a_costly_frame_halves_the_rate_down_to_the_floor_then_calm_brings_it_back():
    """Frames too costly even at the floor: 'lagging'; cheap ones raise the rate step by step."""
    pace = LivePace(20.0, min_rate_hz=2.0)
    for k in range(10):  # a frame costing 200 ms, over a quarter of its interval even at 2 Hz
        pace.frame_cost(0.5 * k, 0.2)
    assert pace.rate_hz == 2.0 and pace.slowed >= 3
    assert pace.lagging  # over budget even at the slowest rate: the picture says so
    t = 5.0
    while t < 60.0 and pace.rate_hz < 20.0:
        pace.frame_cost(t, 0.001)  # cheap frames
        t += 0.1
    assert pace.rate_hz == 20.0
    assert t > 5.0 + 2.0 * (20.0 - 2.0) / pace.step_hz - 1.0  # back up step by step, not at once


def test_a_slow_drain_lowers_the_rate_and_a_very_slow_one_says_lagging():
    pace = LivePace(25.0)
    pace.drained(1.0, 0.05)
    assert pace.rate_hz == 25.0 and not pace.lagging
    pace.drained(2.0, 0.4)
    assert pace.rate_hz == 12.5 and not pace.lagging
    pace.drained(3.0, 2.0)  # the flush timed out
    assert pace.lagging and pace.rate_hz == 6.25
    pace.frame_cost(10.0, 0.0)
    assert pace.rate_hz == 6.25  # no raise while the picture is known to be late
    pace.drained(11.0, 0.01)
    assert not pace.lagging


def test_no_live_viewer_sends_nothing():
    pace = LivePace(0.0)
    assert frames_sent(pace, 0.0, 2.0) == 0
