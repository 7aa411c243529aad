"""The station's session parts on their own: the engagement table, the link estimate, arrivals."""

import math

import pytest

from rps_gcs.session.engagement import (MODE_REQUESTS_MAX, PARAM_REQUESTS_MAX, TRANSITIONS, Engagement, Event,
                                        ParamReader, Phase)
from rps_gcs.session.link import ArrivalWindow, LinkMonitor


def test_every_phase_is_in_the_table_and_aborted_is_final():
    assert set(TRANSITIONS) == set(Phase)
    assert TRANSITIONS[Phase.ABORTED] == {}
    reachable = {Phase.WAITING} | {nxt for row in TRANSITIONS.values() for nxt in row.values()}
    assert reachable == set(Phase)


def test_a_mode_hand_over_from_request_to_pilot_take_over():
    e = Engagement(take_mode=True)
    assert e.heartbeat(10, in_commanded_mode=False) is None and e.mode_before == 10
    e.engage(1.0)
    assert e.phase is Phase.FLYING and e.mode_request_due(1.0, mode_delay_s=0.0)
    assert e.requested(1.0) == 1 and not e.mode_request_due(1.5, 0.0)  # one a second
    assert e.heartbeat(15, in_commanded_mode=True) == ("autopilot in the commanded mode (custom_mode 15)", "INFO")
    assert e.phase is Phase.IN_MODE and not e.mode_request_due(5.0, 0.0)
    text, level = e.heartbeat(10, in_commanded_mode=False)
    assert e.phase is Phase.OVERRIDDEN and level == "WARN" and "not re-requesting" in text
    assert e.heartbeat(15, in_commanded_mode=True) is None  # never fought back for
    assert e.as_dict()["lost"] and e.as_dict()["before"] == 10
    assert e.hand_back_due() and not e.hand_back_due()  # once


def test_mode_requests_are_bounded_and_need_the_delay():
    e = Engagement(take_mode=True)
    e.engage(0.0)
    assert not e.mode_request_due(0.5, mode_delay_s=1.0)
    sent = 0
    for k in range(20):
        if e.mode_request_due(1.0 + k, 1.0):
            e.requested(1.0 + k)
            sent += 1
    assert sent == MODE_REQUESTS_MAX and e.phase is Phase.FLYING


def test_no_mode_requested_means_nothing_to_hand_back():
    e = Engagement(take_mode=False)
    e.engage(0.0)
    assert not e.mode_request_due(10.0, 0.0) and e.heartbeat(3, False) is None and not e.hand_back_due()


def test_an_error_aborts_from_any_flying_phase_and_illegal_events_raise():
    e = Engagement(take_mode=True)
    with pytest.raises(RuntimeError, match="error in phase waiting"):
        e.abort()
    e.engage(0.0)
    e.abort()
    assert e.aborted
    with pytest.raises(RuntimeError):
        e._fire(Event.ENGAGE)


def test_param_reader_asks_for_the_missing_ones_then_gives_up():
    r = ParamReader()
    wanted = ("A", "B")
    assert r.names_to_request(wanted, missing=wanted) == ["A", "B"]
    assert r.received("A", 1.0) and not r.received("A", 1.0)
    assert r.names_to_request(wanted, missing=("B",)) == ["B"]
    for _ in range(PARAM_REQUESTS_MAX):
        r.names_to_request(wanted, missing=("B",))
    assert r.requests == PARAM_REQUESTS_MAX and r.failed
    assert r.names_to_request(wanted, missing=()) is None


def test_arrival_window_counts_within_the_window_only():
    w = ArrivalWindow(1.0)
    for k in range(100):
        w.add(k * 0.02)  # 50 Hz for 2 s
    assert w.count(1.98, 1.0) == 51 and w.count(1.98, 0.5) == 26
    assert w.count(10.0, 1.0) == 0


def test_link_estimate_is_one_formula_downlink_age_uplink_the_rest():
    m = LinkMonitor(known_uplink_s=0.25, known_downlink_s=0.25, telemetry_rate_hz=50.0, failsafe_timeout_s=0.5)
    est = m.estimate
    assert not est.valid and (est.uplink_s, est.downlink_s) == (0.25, 0.25) and math.isnan(est.rtt_s)
    m.round_trip(0.8)  # a round trip alone splits nothing: no sample aged by the clock offset yet
    assert not m.estimate.valid and (m.estimate.uplink_s, m.estimate.downlink_s) == (0.25, 0.25)
    m.sample_age(0.3)
    est = m.estimate
    assert (est.downlink_s, est.rtt_s) == (0.3, 0.8) and est.uplink_s == pytest.approx(0.5)
    for _ in range(3):
        m.round_trip(0.2)  # shorter round trips than the downlink: the uplink cannot go negative
    assert m.estimate.rtt_s == 0.2 and m.estimate.uplink_s == 0.0 and m.estimate.downlink_s == 0.2
    m.reset()
    assert not m.estimate.valid


def test_link_estimate_is_a_median_one_late_sample_or_reply_moves_nothing():
    m = LinkMonitor(known_uplink_s=0.25, known_downlink_s=0.25, telemetry_rate_hz=100.0, failsafe_timeout_s=0.5)
    for k in range(100):
        m.sample_age(0.25 + 0.001 * (k % 5))
        if k % 20 == 0:
            m.round_trip(0.5)
    m.sample_age(2.04)  # read two seconds late by a loaded station
    m.round_trip(3.0)  # one reply stuck behind it
    m.sample_age(float("nan"))
    m.round_trip(float("inf"))
    est = m.estimate
    assert est.downlink_s == pytest.approx(0.252) and est.rtt_s == 0.5 and est.uplink_s == pytest.approx(0.248)


def test_failsafe_enters_once_and_ends_on_the_next_sample():
    m = LinkMonitor(0.0, 0.0, telemetry_rate_hz=50.0, failsafe_timeout_s=0.5)
    m.arrived(0.0)
    assert not m.check_silence(0.4)
    assert m.check_silence(0.6) and m.failsafe and not m.check_silence(0.7)
    assert m.arrived(0.8) and not m.failsafe
    for k in range(50):
        m.arrived(1.0 + k * 0.02)
    assert m.flowing(1.98) and not m.slow(1.98) and m.loss(1.98) == pytest.approx(0.0)
    assert m.slow(3.0) and m.loss(3.0) == 1.0


def test_loss_is_judged_only_once_a_whole_window_lies_after_the_first_sample():
    m = LinkMonitor(0.25, 0.25, telemetry_rate_hz=50.0, failsafe_timeout_s=0.5)
    assert m.judged_loss(0.5) is None  # nothing heard yet
    for k in range(16):  # the first 0.3 s of samples, from t = 0.8 s
        m.arrived(0.8 + 0.02 * k)
    assert m.loss(1.1) == pytest.approx(0.68)  # a part-filled window: "loss 68 %" at t = 1.1 s (issue 31)
    assert m.judged_loss(1.1) is None
    for k in range(16, 60):
        m.arrived(0.8 + 0.02 * k)
    assert m.judged_loss(1.8) == pytest.approx(0.0)  # a full second of them: a figure
    assert m.judged_loss(2.5) == pytest.approx(0.5)  # the half second of silence since is real loss


def test_at_a_low_rate_the_loss_window_is_long_enough_to_expect_twenty_samples():
    m = LinkMonitor(0.25, 0.25, telemetry_rate_hz=4.0, failsafe_timeout_s=2.0)
    assert m.loss_window_s == pytest.approx(5.0)
    for k in range(1, 21):
        if k != 10:  # one lost of 20: 5 %, not the 25 % one second would read
            m.arrived(0.25 * k)
    assert m.judged_loss(5.0) is None and m.judged_loss(5.25) == pytest.approx(0.05)
