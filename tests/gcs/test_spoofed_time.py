"""Issue 11, item 3: telemetry stamped in the future (by the TIMESYNC offset) is refused, so a
spoofer's 'newer' samples cannot make the real ones look stale."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.mavlink.endpoint import GcsEndpoint, Kinematics, Load
from tests.support.frames import OFFSET_S, ONE_WAY_S, Vehicle



def synced_endpoint(now_s: float = 10.0) -> tuple[GcsEndpoint, Vehicle]:
    ep, v = GcsEndpoint(target_system=1), Vehicle()
    ep.timesync_request(now_s)
    ts1 = int(now_s * 1e9)
    tc1 = int((now_s + ONE_WAY_S - OFFSET_S) * 1e9)  # the vehicle's clock when the request arrived
    ep.receive(now_s + 2 * ONE_WAY_S, v.frame(v.mav.timesync_encode(tc1, ts1)))
    assert ep.sync.best(now_s + 1.0) is not None
    return ep, v


def received(ep: GcsEndpoint, now_s: float, frames: list[bytes]) -> list:
    out = []
    for fr in frames:
        out += ep.receive(now_s, fr)
    return [e for e in out if isinstance(e, (Kinematics, Load))]


def test_a_real_sample_passes_and_one_stamped_ahead_is_refused():
    ep, v = synced_endpoint()
    now = 11.0
    real = received(ep, now, v.pair(now - ONE_WAY_S - OFFSET_S))
    assert len(real) == 2
    spoof = received(ep, now, v.pair(now - ONE_WAY_S - OFFSET_S + 0.5))
    assert spoof == [] and ep.counters.rx_future_stamped == 2
    # an asymmetric link (uplink 0.05 s, downlink 0.45 s, same RTT) still passes real samples:
    # the estimated age of a real sample is about RTT/2 whatever the asymmetry
    ep2, v2 = GcsEndpoint(target_system=1), Vehicle()
    ep2.timesync_request(10.0)
    ep2.receive(10.5, v2.frame(v2.mav.timesync_encode(int((10.05 - OFFSET_S) * 1e9), int(10.0 * 1e9))))
    assert len(received(ep2, now, v2.pair(now - 0.45 - OFFSET_S))) == 2
    assert ep2.counters.rx_future_stamped == 0


def test_before_timesync_nothing_is_refused_for_its_stamp():
    ep, v = GcsEndpoint(target_system=1), Vehicle()
    assert len(received(ep, 11.0, v.pair(1e5))) == 2 and ep.counters.rx_future_stamped == 0


def test_a_spoofer_ahead_in_time_does_not_starve_the_real_telemetry(tmp_path):
    from rps_gcs.config.gcs import load_gcs_config
    from rps_gcs.connection import parse_connection
    from rps_gcs.process import GcsProcess

    t = [0.0]
    cfg = load_gcs_config(Path(__file__).resolve().parents[2] / "configs" / "gcs.toml", [])
    proc = GcsProcess(cfg, parse_connection("udpout:127.0.0.1:9"), tmp_path, viewer="none", clock=lambda: t[0])
    try:
        v = Vehicle()
        proc.on_datagram(v.frame(v.mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC,
                                                        0, 0, 4)), None)
        t[0] = 1.0
        proc.ep.timesync_request(1.0)
        t[0] = 1.0 + 2 * ONE_WAY_S
        proc.on_datagram(v.frame(v.mav.timesync_encode(int((1.0 + ONE_WAY_S - OFFSET_S) * 1e9), int(1e9))), None)
        for k in range(100):  # 10 Hz real telemetry and a spoofer's copy stamped 0.5 s ahead
            t[0] = 2.0 + 0.1 * k
            stamp = t[0] - ONE_WAY_S - OFFSET_S
            for fr in v.pair(stamp + 0.5) + v.pair(stamp):
                proc.on_datagram(fr, None)
        assert proc.intake.counts.stale_samples == 0 and proc.record.sample_count == 100
        assert proc.ep.counters.rx_future_stamped == 200
        assert len([e for e in proc.outputs.events if "future" in e["text"]]) <= 2  # coalesced
        assert not any("restarted" in e["text"] for e in proc.outputs.events)
    finally:
        proc.outputs.display.close()
