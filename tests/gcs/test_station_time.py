"""Issue 26: the station knows its own time. Pure cores only: a sample stamped long ago never
drives a command, a measured link never gives a horizon over its bound, a link that does not
add up (a forged TIMESYNC) is suspect, a backlog is not flown as fresh, the station's lateness
is a status, and summary.json's status covers the whole flight."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from rps_gcs.config.gcs import GcsFile, sample_age_bound_s
from rps_gcs.config.schema import ControllerConfig, PredictorConfig, ReferenceConfig
from rps_gcs.mavlink.endpoint import Retargeted
from rps_gcs.mavlink.timesync import TimesyncEstimator
from rps_gcs.session.health import Health
from rps_gcs.session.link import LinkMonitor
from rps_gcs.session.record import FlightRecord
from rps_gcs.station import LinkEstimate, Station, Telemetry

UP, DOWN, RATE, BOUND = 0.25, 0.25, 50.0, 0.75


def station(horizon="known", bound=BOUND) -> Station:
    return Station(ControllerConfig(), PredictorConfig(horizon=horizon), ReferenceConfig(), RATE, UP, DOWN, bound)


def fly(st: Station, t0: float, t1: float, age_s: float, measured=None) -> list:
    """Ticks from t0 to t1 with a sample ``age_s`` old (on the vehicle's clock) arriving each tick."""
    ticks = []
    for k in range(round((t1 - t0) * RATE)):
        t = t0 + k / RATE
        st.ingest(Telemetry(t_meas_s=t - age_s, t_arrival_s=t, theta_rad=0.0, n_y_g=1.0))
        ticks.append(st.tick(t, measured=measured))
    return ticks


@pytest.mark.parametrize("horizon", ["known", "measured"])
@pytest.mark.parametrize("age_s", [2.0, 30.0, 300.0])
def test_an_old_sample_never_drives_a_command_in_either_horizon_mode(horizon, age_s):
    """A sample that arrived just now (so the known-delay age reads fresh) but was measured
    ``age_s`` ago: the tick holds level flight, says so, and records 0 in the command history."""
    link = LinkEstimate(True, UP, DOWN, UP + DOWN)
    st = station(horizon)
    old = fly(st, 1.0, 3.0, age_s, link)  # the 0.35 rad step asked for, only old samples to fly it from
    assert all(t.stale and t.u_g == 0.0 and t.sample_age_s == pytest.approx(age_s) for t in old)
    assert st.stale_ticks == len(old) and all(st.history.value_at(t.t_s) == 0.0 for t in old)

    st = station(horizon)
    fresh = fly(st, 1.0, 3.0, DOWN, link)  # flown from fresh samples ...
    assert not any(t.stale for t in fresh) and max(abs(t.u_g) for t in fresh) > 0.5
    old = fly(st, 3.0, 5.0, age_s, link)  # ... then only old ones come: the last fresh one ages out
    assert all(t.stale == (t.sample_age_s > BOUND) for t in old)
    assert all(t.u_g == 0.0 and st.history.value_at(t.t_s) == 0.0 for t in old if t.t_s > 3.0 + BOUND - DOWN)
    again = fly(st, 5.0, 6.0, DOWN, link)  # fresh samples again: flying resumes at once
    assert not any(t.stale for t in again) and max(abs(t.u_g) for t in again) > 0.1


def test_without_a_bound_the_simulators_fly_every_sample():
    ticks = fly(station(bound=None), 1.0, 2.0, 30.0)
    assert not any(t.stale for t in ticks) and max(abs(t.u_g) for t in ticks) > 0.1


@pytest.mark.parametrize("rtt_s", [3.5, 30.0])
def test_a_measured_link_over_the_bound_gives_no_horizon_above_it(rtt_s):
    st = Station(ControllerConfig(), PredictorConfig(horizon="measured"), ReferenceConfig(), RATE, UP, DOWN,
                 max_sample_age_s=None)  # no age bound: the horizon bound alone
    link = LinkEstimate(True, rtt_s / 2, rtt_s / 2, rtt_s)
    ticks = fly(st, 1.0, 2.0, DOWN, link)
    assert all(t.horizon_s <= st.max_horizon_s for t in ticks)
    assert ticks[-1].horizon_s == pytest.approx(UP + DOWN, abs=0.03)  # the configured delays, not 30 s
    # samples that old, over a link measured short: held, that horizon never flown
    st = Station(ControllerConfig(), PredictorConfig(horizon="measured"), ReferenceConfig(), RATE, UP, DOWN)
    held = fly(st, 2.0, 3.0, rtt_s, LinkEstimate(True, 0.2, 0.2, 0.4))
    assert all(t.stale and t.u_g == 0.0 for t in held)


def test_a_suspect_estimate_is_not_flown():
    st = station("measured")
    ticks = fly(st, 1.0, 2.0, DOWN, LinkEstimate(True, 0.9, 0.1, 1.0, suspect="forged"))
    assert ticks[-1].horizon_s == pytest.approx(UP + DOWN, abs=0.03)


def test_the_default_age_bound_is_the_expected_downlink_plus_the_failsafe_timeout():
    cfg = GcsFile()
    assert sample_age_bound_s(cfg) == cfg.link.downlink_delay_s + cfg.station.failsafe_timeout_s
    measured = GcsFile.model_validate({"predictor": {"horizon": "measured", "max_horizon_s": 2.0}})
    assert sample_age_bound_s(measured) == 1.0 + measured.station.failsafe_timeout_s
    assert sample_age_bound_s(GcsFile.model_validate({"station": {"max_sample_age_s": 0.4}})) == 0.4


# ---- the link estimate ------------------------------------------------------------------
def synced(offset_s: float, rtt_s: float = 0.5, t_s: float = 1.0) -> TimesyncEstimator:
    """A TIMESYNC estimator that took one reply giving ``offset_s`` (station - vehicle)."""
    sync = TimesyncEstimator()
    ts1 = round((t_s - rtt_s) * 1e9)
    sync.on_request(ts1)
    tc1 = round((t_s - rtt_s / 2 - offset_s) * 1e9)
    assert sync.on_reply(t_s, ts1, tc1) is not None
    return sync


def monitor(sync: TimesyncEstimator, true_offset_s: float, down_s: float = DOWN, n: int = 30) -> LinkMonitor:
    """Samples measured ``down_s`` before they arrived, stamped by the vehicle's true clock and
    moved onto the station's by ``sync``'s offset."""
    link = LinkMonitor(UP, DOWN, RATE, 0.5, max_rtt_s=3.0)
    link.round_trip(sync.latest().rtt_s)
    for k in range(n):
        t = 1.0 + k / RATE
        link.stamp(sync, t, t - down_s - true_offset_s)
    return link


def test_an_honest_link_adds_up():
    link = monitor(synced(-100.0), -100.0)
    assert link.why_suspect(1.5, link) == ""
    est = link.estimate
    assert est.valid and not est.suspect
    assert est.uplink_s >= 0 and est.downlink_s >= 0 and est.uplink_s + est.downlink_s == pytest.approx(est.rtt_s)


@pytest.mark.parametrize("forged_s", [3.0, -3.0])
def test_a_timesync_forged_from_the_start_is_suspect(forged_s):
    """tc1 + 3 s: every sample looks 3 s older than the round trip allows. tc1 - 3 s: real
    samples look stamped in the future (the endpoint refuses them and tells the link)."""
    sync = synced(-100.0 - forged_s)
    link = monitor(sync, -100.0, n=30 if forged_s > 0 else 0)
    if forged_s < 0:
        for k in range(3):
            link.future_stamped(1.0 + k * 0.02)
    assert link.assess(1.1, sync) == ("", link.suspect) and link.suspect
    assert link.estimate.suspect  # and the station does not fly it (test_a_suspect_estimate_is_not_flown)
    est = link.estimate  # the -3 s case has no aged sample to split the round trip with
    assert not est.valid or (0.0 <= est.downlink_s <= est.rtt_s and 0.0 <= est.uplink_s <= est.rtt_s)


@pytest.mark.parametrize("forged_s", [3.0, -3.0])
def test_an_offset_leap_is_refused_and_the_last_good_offset_kept(forged_s):
    sync = synced(-100.0)
    ts1 = round(1.5e9)
    sync.on_request(ts1)
    assert sync.on_reply(2.0, ts1, round((1.75 + 100.0 + forged_s) * 1e9)) is None
    assert sync.jumps_refused == 1 and sync.best(2.0).offset_s == pytest.approx(-100.0)
    link = monitor(sync, -100.0)
    assert "leapt" in link.why_suspect(2.5, sync)
    assert link.why_suspect(4.5, sync) == ""  # RECENT_S after the last refused leap: trusted again


def test_a_round_trip_over_the_bound_is_suspect():
    link = monitor(synced(-100.0, rtt_s=20.0, t_s=40.0), -100.0, down_s=10.0)
    assert "over the" in link.why_suspect(40.0, None)


def test_the_spread_is_reported_not_one_number():
    sync = synced(-100.0)
    link = monitor(sync, -100.0)
    for k in range(5):
        link.assess(2.0 + k, sync)
    sp = link.spread()
    assert sp["rtt_s"]["n"] == 5 and sp["downlink_s"]["p5"] <= sp["downlink_s"]["p95"]


# ---- the station's own lateness and the whole flight ------------------------------------
def test_lateness_is_a_status_said_once_and_timed():
    h = Health(late_bound_s=0.1, hold_s=2.0)
    said = []
    for k in range(500):  # 10 s at 50 Hz, engaged from 1 s; ticks 0.5 s late at 3 s
        t = k / RATE
        if k == 150:
            h.late(t, 0.5, "control ticks")
        said += h.update(t, engaged=t >= 1.0, lost=False, stale=False, suspect="")
    assert [s[0].split(":")[0] for s in said] == ["station overloaded", "station overloaded"]
    assert "500 ms late" in said[0][0]
    d = h.as_dict()["time_in_status_s"]
    assert d["station overloaded"] == pytest.approx(2.0, abs=0.05)
    assert d["waiting"] == pytest.approx(1.0, abs=0.05) and d["flying"] == pytest.approx(7.0 - 0.02, abs=0.05)


def test_stale_and_lost_count_only_once_engaged():
    h = Health()
    assert h.update(0.0, engaged=False, lost=False, stale=True, suspect="") == []
    assert h.update(0.1, engaged=True, lost=False, stale=True, suspect="")[0][0].startswith("stale telemetry")
    assert h.alerts() == ("stale telemetry",)


def test_a_flight_that_tumbles_after_the_profile_is_not_settled():
    """The profile (30 s) flown and settled, then 60 s of a 0.3 rad oscillation: the profile's
    status stays settled, the flight's is the worst window's."""
    rec = FlightRecord(RATE, RATE, profile_duration_s=30.0)
    engaged_at = 0.0
    for k in range(int(90 * RATE)):
        tau = k / RATE
        gamma = 0.1 if tau < 35.0 else 0.1 + 0.3 * math.sin(2.0 * tau)
        rec.sample(tau, tau, gamma, 1.0, engaged_at)
        rec.tick(tau, tau, 0.1, 1.0 + (0.0 if tau < 35.0 else 2.0 * math.sin(2.0 * tau)), 0.0, 0.0)
    out = rec.whole_flight(engaged_at)
    assert out["status_profile"] == "settled"
    assert out["status"] in ("limit_cycle", "diverged")
    fw = out["flight_windows"]
    assert fw["count"]["settled"] >= 1 and fw["count"]["limit_cycle"] + fw["count"]["diverged"] >= 10
    assert fw["worst"]["t_start_s"] >= 35.0 - 5.0


# ---- a backlog, through the process's intake (no sockets: the batch a wake-up would read) ----
def test_a_backlog_is_counted_and_only_its_newest_sample_flown(tmp_path):
    from pathlib import Path

    from pymavlink.dialects.v20 import common as mavlink

    from tests.support.frames import OFFSET_S, ONE_WAY_S, Vehicle

    from rps_gcs.config.gcs import load_gcs_config
    from rps_gcs.connection import parse_connection
    from rps_gcs.process import GcsProcess

    t = [0.0]
    cfg = load_gcs_config(Path(__file__).resolve().parents[2] / "configs" / "gcs.toml", [])
    proc = GcsProcess(cfg, parse_connection("udpout:127.0.0.1:9"), tmp_path, viewer="none", clock=lambda: t[0])
    try:
        v = Vehicle()
        proc.on_datagrams([(v.frame(v.mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC,
                                                            0, 0, 4)), None, 0.0)])
        t[0] = 1.0
        proc.ep.timesync_request(1.0)
        t[0] = 1.0 + 2 * ONE_WAY_S
        proc.on_datagrams([(v.frame(v.mav.timesync_encode(int((1.0 + ONE_WAY_S - OFFSET_S) * 1e9), int(1e9))),
                            None, 0.0)])
        # a fresh batch (waited 0-20 ms each): every sample flown and recorded
        t[0] = 3.0
        fresh = [(fr, None, 0.02 - 0.002 * k) for k in range(10)
                 for fr in v.pair(t[0] - 0.02 + 0.002 * k - ONE_WAY_S - OFFSET_S)]
        proc.on_datagrams(fresh)
        assert proc.record.sample_count == 10 and proc.intake.counts.backlog_dropped == 0
        # the station was descheduled for 5 s: 250 samples waited in the kernel, the newest 20 ms;
        # the last five waited no longer than the backlog bound (0.1 s) and are flown as they came
        t[0] = 8.0
        backlog = [(fr, None, 5.0 - 0.02 * k) for k in range(250)
                   for fr in v.pair(t[0] - 5.0 + 0.02 * k - ONE_WAY_S - OFFSET_S)]
        proc.on_datagrams(backlog)
        assert proc.intake.counts.backlog_dropped == 245 and proc.record.sample_count == 15
        newest = proc.station.latest
        assert newest.t_arrival_s == pytest.approx(8.0 - 0.02, abs=1e-6)  # timed when it came, not when read
        assert t[0] - newest.t_meas_s == pytest.approx(ONE_WAY_S + 0.02, abs=2e-3)
        assert proc.health.worst_late_s == pytest.approx(5.0)
        assert proc.link.arrivals.count(8.0, 1.0) == 50  # the link's rate counts the dropped ones too
    finally:
        proc.outputs.display.close()


# ---- which vehicle: first-heard capture (issue 28, item 1) -------------------------------
def _heartbeat(v, autopilot=None):
    from pymavlink.dialects.v20 import common as mavlink

    return v.frame(v.mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, autopilot or mavlink.MAV_AUTOPILOT_GENERIC,
                                          0, 0, 4))


def test_a_strangers_heartbeats_before_the_vehicle_do_not_capture_the_station():
    from tests.support.frames import Vehicle

    from rps_gcs.mavlink.endpoint import GcsEndpoint

    ep, stranger, vehicle = GcsEndpoint(), Vehicle(sysid=9), Vehicle(sysid=1)
    for k in range(3):  # three heartbeats, then silence
        ep.receive(float(k), _heartbeat(stranger))
    assert ep.target_system == 9 and not ep.target_locked  # followed provisionally
    ep.receive(2.5, _heartbeat(vehicle))
    assert ep.target_system == 9 and ep.others_heard(2.5) == [1]  # two on the link: said
    events = ep.receive(5.5, _heartbeat(vehicle))  # the stranger silent for 3.5 s
    assert ep.target_system == 1 and Retargeted(9, 1) in events and ep.others_heard(5.5) == []
    ep.receive(5.6, vehicle.pair(100.0)[0])  # the vehicle streams: kept for the run
    assert ep.target_locked
    ep.receive(20.0, _heartbeat(stranger))
    ep.receive(30.0, _heartbeat(stranger))
    assert ep.target_system == 1 and ep.others_heard(30.0) == [9]


def test_the_first_autopilot_that_streams_is_the_vehicle():
    from tests.support.frames import Vehicle

    from rps_gcs.mavlink.endpoint import GcsEndpoint

    ep, stranger, vehicle = GcsEndpoint(), Vehicle(sysid=9), Vehicle(sysid=1)
    ep.receive(0.0, _heartbeat(stranger))
    ep.receive(0.5, _heartbeat(vehicle))
    assert ep.target_system == 9 and not ep.target_locked  # a stranger beating on: followed provisionally
    events = ep.receive(0.6, vehicle.pair(100.0)[0])  # the vehicle streams (its default 1 Hz streams)
    assert ep.target_system == 1 and ep.target_locked and events[0] == Retargeted(9, 1)
    ep.receive(1.0, _heartbeat(stranger))
    assert ep.target_system == 1 and ep.others_heard(1.0) == [9]


def test_a_configured_target_is_never_replaced():
    from tests.support.frames import Vehicle

    from rps_gcs.mavlink.endpoint import GcsEndpoint

    ep, stranger = GcsEndpoint(target_system=1), Vehicle(sysid=9)
    events = [e for k in range(10) for e in ep.receive(float(k), _heartbeat(stranger))]
    assert ep.target_system == 1 and events == [] and ep.others_heard(9.0) == [9]


def test_unsigned_beyond_loopback_is_said_at_the_start():
    from rps_gcs.session.checks import signing_notices

    assert signing_notices("udpin", "127.0.0.1", "udpin:127.0.0.1:14550", signed=False) == []
    assert signing_notices("udpin", "0.0.0.0", "udpin:0.0.0.0:14550", signed=True) == []
    for kind, host in (("udpin", "0.0.0.0"), ("udpout", "192.168.1.20"), ("tcp", "10.0.0.2"),
                       ("serial", "/dev/ttyUSB0")):
        (text, level, _), = signing_notices(kind, host, f"{kind}:{host}", signed=False)
        assert level == "WARN" and "UNSIGNED" in text and "signing" in text


# ---- a bumpless take-over (issue 28, item 5) ---------------------------------------------
def test_a_take_over_starts_the_reference_where_the_vehicle_is():
    """A vehicle found climbing at 0.35 rad (a restarted station): the reference and the pilot's
    command hold it there; before, the prefilter started at 0 and the station pushed it over."""
    from rps_gcs.config.gcs import GcsFile
    from rps_gcs.session.pilot_seat import PilotSeat

    gamma = 0.35
    seat = PilotSeat(GcsFile.model_validate({"reference": {"profile": {"kind": "step", "start_s": 1.0,
                                                                        "amplitude_rad": gamma}}}))
    st = station()
    seat.take_over(gamma)
    st.take_over(gamma)
    for k in range(int((UP + DOWN) * RATE)):  # before any command can show in the telemetry
        t = k / RATE
        st.ingest(Telemetry(t - DOWN, t, gamma, 1.0))  # climbing steadily at 0.35 rad
        tick = st.tick(t, seat.command(t))
        assert tick.theta_ref_rad == pytest.approx(gamma, abs=1e-9)
        assert abs(tick.u_g) < 0.06, (t, tick.u_g)  # no pushover
    cold = station()  # not taken over: the reference starts at 0, the first commands push down
    cold.ingest(Telemetry(-DOWN, 0.0, gamma, 1.0))
    assert min(cold.tick(k / RATE, 0.0).u_g for k in range(25)) < -0.3


def test_a_late_wake_up_does_not_fly_the_same_slot_twice(tmp_path, monkeypatch):
    """every() calls at once after an overrun; a wake-up more than a period late then rounds to
    the slot the last tick flew. That slot is done: one control tick per station time (a second
    one would step the controller's state twice for one instant and log two rows at one time)."""
    from rps_gcs import process
    from rps_gcs.config.gcs import load_gcs_config
    from rps_gcs.connection import parse_connection

    cfg = load_gcs_config(Path(__file__).resolve().parents[2] / "configs" / "gcs.toml", [])
    period = 1.0 / cfg.station.control_rate_hz
    t = [0.0]
    proc = process.GcsProcess(cfg, parse_connection("udpout:127.0.0.1:9"), tmp_path, viewer="none",
                              clock=lambda: t[0])
    slots: list[float] = []
    monkeypatch.setattr(process, "watch", lambda _proc, now: slots.append(now))
    try:
        base = proc.now()
        for late in (0.0, 2.4, 2.45, 3.0, 3.49, 4.0):  # in periods past the first slot
            t[0] += (base + late * period - proc.now())
            proc.control_tick()
    finally:
        proc.outputs.display.close()
    assert len(slots) == 4 and slots == sorted(set(slots))  # slots 0, 2, 3, 4: no slot twice
