"""StreamWatch (pure): telemetry that stopped is asked for again within a few periods, then at
most once per round trip; telemetry that flows, or never came, asks for nothing."""

from __future__ import annotations

from rps_gcs.session.link import StreamWatch


def test_flowing_telemetry_asks_for_nothing():
    w = StreamWatch(50.0)
    assert not any(w.due(t / 50.0, t / 50.0 - 0.02, 0.5) for t in range(1, 500))
    assert w.requests == 0


def test_before_any_sample_it_is_the_first_request_s_job_not_this_one():
    assert not StreamWatch(50.0).due(5.0, None, 0.5)


def test_samples_that_stopped_are_asked_for_after_five_periods_then_once_per_round_trip():
    w = StreamWatch(50.0)  # 5 periods at 50 Hz: 0.1 s
    last = 0.0
    assert not w.due(0.09, last, 0.5)
    assert w.due(0.1, last, 0.5)
    times = [0.105 + k * 0.01 for k in range(240)]
    asked = [round(t, 3) for t in times if w.due(t, last, 0.5)]
    assert asked == [0.605, 1.105, 1.605, 2.105]  # a round trip apart: each request had time to work
    assert w.requests == 5


def test_the_retry_is_never_faster_than_its_floor_nor_undone_by_a_nonsense_round_trip():
    for rtt in (0.0, float("nan"), None, -1.0):
        w = StreamWatch(50.0, min_retry_s=0.25)
        assert w.due(1.0, 0.0, rtt)
        assert not w.due(1.2, 0.0, rtt) and w.due(1.25, 0.0, rtt)


def test_a_slow_rate_waits_five_of_its_own_periods():
    w = StreamWatch(2.0)  # 2 Hz: 2.5 s
    assert not w.due(2.4, 0.0, 0.5) and w.due(2.5, 0.0, 0.5)


def test_a_vehicle_slower_than_asked_is_judged_by_its_own_pace():
    """An autopilot that streams 10 Hz when 50 Hz was asked (a cap of its own) is not asked again
    every round trip: five of *its* intervals (0.5 s) first."""
    w = StreamWatch(50.0)
    assert not w.due(0.45, 0.0, 0.5, typical_interval_s=0.1)
    assert w.due(0.5, 0.0, 0.5, typical_interval_s=0.1)
    assert StreamWatch(50.0).due(0.15, 0.0, 0.5, typical_interval_s=0.02)  # at the pace asked: 0.1 s


def test_the_typical_interval_is_the_samples_spacing_not_a_silence():
    from rps_gcs.session.link import LinkMonitor

    link = LinkMonitor(0.25, 0.25, 50.0, 0.5)
    assert link.typical_interval_s is None
    for k in range(20):
        link.arrived(k * 0.02)
    link.arrived(5.0)  # 4.6 s of silence, then samples again
    link.arrived(5.02)
    assert abs(link.typical_interval_s - 0.02) < 1e-9
