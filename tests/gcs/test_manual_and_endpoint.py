"""Pure MAVLink pieces of the station: stick mapping, endpoint dispatch, bad bytes, TIMESYNC."""

import os
import random

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.mavlink.endpoint import Assembler, GcsEndpoint, Kinematics, Load, Synced, VehicleHeartbeat
from rps_gcs.pilot.manual import ManualControlInput, stick_to_theta_c
from tests.support.frames import frame, vehicle


def test_stick_back_commands_a_climb():
    assert stick_to_theta_c(-1000, 0.35) == pytest.approx(0.35)
    assert stick_to_theta_c(500, 0.35) == pytest.approx(-0.175)
    assert stick_to_theta_c(-5000, 0.35) == pytest.approx(0.35)  # clipped to full scale
    mav, cap = vehicle(255)
    mi = ManualControlInput(0.35)
    assert mi.receive(1.0, frame(mav, cap, mav.manual_control_encode(1, -400, 0, 500, 0, 0))) == pytest.approx(0.14)
    mi.receive(1.1, b"\xfd\x00garbage")
    assert mi.theta_c_rad == pytest.approx(0.14)


def test_endpoint_follows_one_vehicle_and_decodes_telemetry():
    ep = GcsEndpoint()
    v1, c1 = vehicle(1)
    v2, c2 = vehicle(7)
    hb = frame(v1, c1, v1.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, 0, 1, 4))
    events = ep.receive(0.0, hb)
    assert isinstance(events[0], VehicleHeartbeat) and ep.target_system == 1
    other = frame(v2, c2, v2.local_position_ned_encode(10, 0, 0, 0, 100.0, 0, -10.0))
    assert ep.receive(0.1, other) == [] and ep.counters.rx_other_system == 1
    kin = ep.receive(0.2, frame(v1, c1, v1.local_position_ned_encode(1000, 0, 0, 0, 240.0, 0, -24.0)))[-1]
    assert isinstance(kin, Kinematics) and kin.gamma_rad == pytest.approx(0.0997, abs=1e-4)
    load = ep.receive(0.2, frame(v1, c1, v1.highres_imu_encode(1_000_000, 0, 0, -2 * 9.80665, 0, 0, 0, 0, 0, 0,
                                                                0, 0, 0, 0, 0)))[0]
    assert isinstance(load, Load) and load.n_y_g == pytest.approx(2.0)
    asm = Assembler()
    assert asm.add(kin) is None
    t, gamma, n_y, speed = asm.add(load)
    assert (t, n_y) == (1.0, pytest.approx(2.0)) and speed == pytest.approx(241.2, abs=0.1)


def test_timesync_reply_gives_rtt_and_offset():
    ep = GcsEndpoint(target_system=1)
    v, c = vehicle(1)
    ep.timesync_request(10.0)
    ep.take_frames()
    # the vehicle's clock is 3 s behind ours; the reply arrives 0.4 s after we asked
    reply = frame(v, c, v.timesync_encode(int((10.2 - 3.0) * 1e9), int(10.0 * 1e9)))
    ev = ep.receive(10.4, reply)[0]
    assert isinstance(ev, Synced)
    assert ev.sample.rtt_s == pytest.approx(0.4)
    assert ev.sample.offset_s == pytest.approx(3.0)


def test_random_and_mutated_bytes_are_counted_never_raised():
    ep = GcsEndpoint(target_system=1)
    v, c = vehicle(1)
    good = frame(v, c, v.local_position_ned_encode(1000, 0, 0, 0, 240.0, 0, -24.0))
    rng = random.Random(4)
    for i in range(3000):
        if i % 3 == 0:
            data = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300)))
        else:
            b = bytearray(good)
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
            data = bytes(b[: rng.randint(1, len(b))]) if i % 3 == 2 else bytes(b)
        ep.receive(i * 0.01, data)
    assert ep.counters.rx_bad > 1000
    # and the endpoint still decodes a good frame afterwards
    assert any(isinstance(e, Kinematics) for e in ep.receive(99.0, good + good))
