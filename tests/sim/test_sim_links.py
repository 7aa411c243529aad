"""Realistic links in the lockstep: netem specs in [link], the TIMESYNC exchange through the same
links, the measured horizon, and the counters in metrics.json."""

import os

import numpy as np
import pytest

from rps_gcs.config import ConfigError
from rps_sim.config import load_sim_config
from rps_sim.links import FRAME_BYTES, link_plan
from rps_sim.lockstep import run
from rps_sim.metrics import compute

CASE2 = "configs/case2.toml"


def _cfg(*sets):
    return load_sim_config(CASE2, list(sets))


@pytest.mark.parametrize("sets, key", [
    (["link.uplink_netem=delay 250 loss 1%"], "link.uplink_netem"),  # a time without its unit
    (["link.downlink_netem=delay 250ms loss 150%"], "link.downlink_netem"),
    (["link.uplink_netem=delay 400ms"], "link.uplink_netem"),  # case2 says uplink_delay_s = 0.25
    (["link.timesync_hz=3"], "link.timesync_hz"),  # 200 Hz / 3 is not a whole number of ticks
])
def test_a_bad_link_names_its_key(sets, key):
    with pytest.raises(ConfigError) as exc:
        _cfg(*sets)
    assert exc.value.key == key and exc.value.reason


def test_a_spec_with_the_same_delay_keeps_it_as_the_predictors_nominal():
    cfg = _cfg("link.uplink_netem=delay 250ms 20ms")
    assert cfg.file.link.uplink_delay_s == 0.25 and cfg.predictor_uplink_s == 0.25


def test_frame_sizes_are_the_packed_mavlink_frames():
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import common as m

    from rps_gcs.adapters.rps import rps_frames

    gcs, veh = m.MAVLink(None, 255, 190), m.MAVLink(None, 1, 1)
    cmd, _ = rps_frames(12.34, 1.5, 246.0, 0.05, 0.0, 1, 1)
    assert [len(x.pack(gcs)) for x in cmd] == [FRAME_BYTES["SET_ATTITUDE_TARGET"], FRAME_BYTES["NAMED_VALUE_FLOAT"]]
    assert len(veh.local_position_ned_encode(12340, 1234.5, 0.0, -55.2, 245.6, 0.0, -12.3).pack(veh)) == \
        FRAME_BYTES["LOCAL_POSITION_NED"]
    imu = veh.highres_imu_encode(12340000, 0.5, 0.0, -9.9, 0.0, 0.01, 0.0, 0, 0, 0, 35000.0, 30000.0, 8000.0,
                                 -37.0, 0b1_1110_0011_1111)
    assert len(imu.pack(veh)) == FRAME_BYTES["HIGHRES_IMU"]
    assert len(gcs.timesync_encode(0, 12340000000).pack(gcs)) == FRAME_BYTES["TIMESYNC"]


def test_a_lossy_link_loses_about_its_share_and_corruption_counts_as_loss():
    cfg = _cfg("sim.duration_s=60", "link.uplink_netem=delay 250ms loss 10%",
               "link.downlink_netem=delay 250ms corrupt 5%")
    plan = link_plan(cfg, 1e-3)
    up, down = plan.counters["uplink"], plan.counters["downlink"]
    assert up["sent"] == 12001 + 121 and up["delivered"] + up["lost"] == up["sent"]
    assert 0.09 < up["lost"] / up["sent"] < 0.11
    assert down["corrupted"] == down["lost"] and 0.04 < down["lost"] / down["sent"] < 0.06
    assert len(plan.downlink) + len(plan.timesync.reply) == down["delivered"]


def test_jitter_reorders_and_a_rate_keeps_order():
    jitter = link_plan(_cfg("link.uplink_netem=delay 250ms 20ms"), 1e-3)
    assert jitter.counters["uplink"]["reordered"] > 0
    assert np.any(np.diff(jitter.uplink.packet) < 0)
    paced = link_plan(_cfg("link.uplink_netem=delay 250ms 20ms rate 1mbit"), 1e-3)
    assert paced.counters["uplink"]["reordered"] == 0  # netem's rate queue is FIFO
    assert np.all(np.diff(paced.uplink.packet) > 0)


def test_same_config_and_seed_give_the_same_run_bit_for_bit():
    sets = ["sim.duration_s=3", "link.uplink_netem=delay 250ms 30ms loss 5% duplicate 2%",
            "link.downlink_netem=delay 250ms 30ms loss 2%", "predictor.horizon=measured"]
    a, b = run(_cfg(*sets)), run(_cfg(*sets))
    assert np.array_equal(a.array("u_g"), b.array("u_g"))
    assert a.link_counters == b.link_counters
    c = run(_cfg(*sets, "sim.seed=2"))
    assert not np.array_equal(a.array("u_g"), c.array("u_g"))


def test_measured_horizon_finds_the_round_trip_of_an_asymmetric_link():
    """Up 0.3 s, down 0.1 s: TIMESYNC measures the RTT (0.4 s) and the station's horizon (age +
    uplink) becomes the true 0.4 s. The split is RTT/2 each way: TIMESYNC cannot see the
    asymmetry (its clock offset absorbs half of it), and the prediction does not need it, so
    the predicted state matches the known-delay run's once the first exchange is back. (The
    reference preview does use the uplink alone: compared with preview = "now".)"""
    sets = ["sim.duration_s=5", "link.uplink_delay_s=0.3", "link.downlink_delay_s=0.1", "reference.preview=now"]
    measured = run(_cfg(*sets, "predictor.horizon=measured"))
    known = run(_cfg(*sets))
    m = measured.measured_link
    assert m.valid and m.rtt_s == pytest.approx(0.4, abs=1e-9)
    assert m.uplink_s == pytest.approx(0.2, abs=1e-9) and m.downlink_s == pytest.approx(0.2, abs=1e-9)
    t = measured.array("t_s")
    later = t > 1.0
    horizon = measured.array("telemetry_age_s") + m.uplink_s
    assert np.allclose(horizon[later], known.array("telemetry_age_s")[later] + 0.3, atol=1e-9)
    dtheta = np.abs(measured.array("theta_pred_rad") - known.array("theta_pred_rad"))[later]
    assert dtheta.max() < 1e-4
    metrics = compute(measured)["link"]["measured"]
    assert metrics["rtt_s"] == pytest.approx(0.4, abs=1e-9)


def test_measured_horizon_on_a_jittery_link_tracks_the_mean():
    r = run(_cfg("sim.duration_s=6", "link.uplink_netem=delay 300ms 20ms", "link.downlink_delay_s=0.1",
                 "link.uplink_delay_s=0.3", "predictor.horizon=measured"))
    m = r.measured_link
    # the fastest of the last 8 exchanges' RTT: within the jitter of 0.4 s, from below
    assert 0.37 < m.rtt_s < 0.41
    assert m.uplink_s + m.downlink_s == pytest.approx(m.rtt_s, abs=0.03)


def test_case2_with_a_jittery_link_still_settles():
    m = compute(run(_cfg("link.uplink_netem=delay 250ms 20ms", "link.downlink_netem=delay 250ms 20ms")))
    assert m["status"] == "settled", m
    assert m["link"]["uplink"]["reordered"] > 0
