"""Property-based fuzzing (hypothesis) of the pure parsing and mapping code.

Each property runs a bounded number of examples (``max_examples``) with no deadline surprises:
the receive paths must never raise on any bytes, must count what they drop, and must not
turn a damaged frame into a message.
"""

from __future__ import annotations

import math
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rps_gcs.mavlink.carrier import n_yc_to_pitch_rate, pitch_rate_to_n_yc
from rps_gcs.mavlink.endpoint import (AirData, Attitude, CommandAck, GcsEndpoint, Kinematics, Load, ParamValue,
                                      Position, Retargeted, StatusText, Synced, VehicleHeartbeat)
from rps_gcs.pilot.manual import ManualControlInput
from rps_vehicle_emu.link.spec import parse_tc
from tests.support.badbytes import KINDS, STRANGERS, _damage, mutate, valid_frames

FAST = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
EVENT_TYPES = (VehicleHeartbeat, Kinematics, Load, StatusText, CommandAck, Synced, ParamValue, Attitude, AirData,
               Position, Retargeted)
VEHICLE_FRAMES = valid_frames(1)
GCS_FRAMES = valid_frames(255)
STRANGER_FRAMES = [f for s in STRANGERS for f in valid_frames(s)]


def _datagrams(seed_frames):
    """Random bytes, or a seeded mutation of a valid frame (every kind in badbytes.KINDS)."""
    mutated = st.tuples(st.sampled_from(KINDS), st.integers(0, 2**32 - 1)).map(
        lambda ks: mutate(random.Random(ks[1]), ks[0], seed_frames, STRANGER_FRAMES))
    return st.one_of(st.binary(max_size=600), mutated, st.lists(st.sampled_from(seed_frames), max_size=4).map(b"".join))


@pytest.fixture(scope="module")
def vehicle_core():
    from rps_vehicle_emu.emu.config import load_emu_config
    from rps_vehicle_emu.emu.personalities import make_emulated_vehicle
    from tests.support import CONFIGS

    cfg = load_emu_config(CONFIGS / "emu.toml")
    return lambda: make_emulated_vehicle(cfg.file, cfg.airframe)


@FAST
@given(st.lists(_datagrams(VEHICLE_FRAMES), min_size=1, max_size=8))
def test_station_endpoint_never_raises_and_counts_bytes(datagrams):
    ep = GcsEndpoint(target_system=1)
    total = 0
    for d in datagrams:
        events = ep.receive(1.0, d)
        total += len(d)
        assert all(isinstance(e, EVENT_TYPES) for e in events)
    assert ep.counters.rx_bytes == total


@FAST
@given(st.sampled_from(VEHICLE_FRAMES), st.integers(0, 2**32 - 1))
def test_station_never_decodes_a_damaged_frame(frame, seed):
    """One flipped bit in payload or CRC (length intact): the CRC rejects it."""
    ep = GcsEndpoint(target_system=1)
    ep.receive(0.0, frame)  # learn what the intact frame yields
    assert ep.receive(0.0, _damage(random.Random(seed), frame)) == []


@FAST
@given(st.sampled_from(VEHICLE_FRAMES), st.binary(min_size=1, max_size=300))
def test_station_decodes_a_valid_datagram_after_any_bad_one(frame, junk):
    ep = GcsEndpoint(target_system=1)
    ref = GcsEndpoint(target_system=1)
    ep.receive(0.0, frame)
    ref.receive(0.0, frame)
    ep.receive(0.0, junk)
    assert ep.receive(0.0, frame) == ref.receive(0.0, frame)


def test_station_ignores_timesync_replies_it_did_not_ask_for():
    import os

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import common as mav2

    class Cap:
        def __init__(self):
            self.f = []

        def write(self, b):
            self.f.append(bytes(b))

    cap = Cap()
    vehicle = mav2.MAVLink(cap, 1, 1)
    vehicle.send(vehicle.heartbeat_encode(1, 0, 153, 1, 4))
    vehicle.send(vehicle.timesync_encode(4_000_000_000, 123_456_789))  # answers a stranger's ts1 = 0.12 s
    ep = GcsEndpoint()
    for f in cap.f:
        ep.receive(5.0, f)
    assert ep.sync.best(5.0) is None


@FAST
@given(st.lists(_datagrams(GCS_FRAMES), min_size=1, max_size=8))
def test_manual_control_input_never_raises_and_stays_in_range(datagrams):
    m = ManualControlInput(0.35)
    for d in datagrams:
        theta = m.receive(1.0, d)
        assert theta is None or (math.isfinite(theta) and abs(theta) <= 0.35 + 1e-12)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.lists(_datagrams(GCS_FRAMES), min_size=1, max_size=8))
def test_vehicle_core_never_raises_and_obeys_no_bad_input(vehicle_core, datagrams):
    v = vehicle_core()
    n_yc0 = v.vehicle.n_yc_g if hasattr(v.vehicle, "n_yc_g") else None
    for i, d in enumerate(datagrams):
        v.receive(0.01 * (i + 1), d)
        v.poll(0.01 * (i + 1))
    c = v.counters
    assert c.rx_bytes == sum(len(d) for d in datagrams)
    # intact GCS frames in the list may be obeyed; damaged ones never
    intact_cmds = sum(d.count(GCS_FRAMES[1]) + d.count(GCS_FRAMES[16]) for d in datagrams)
    assert c.commands_accepted <= intact_cmds
    if n_yc0 is not None and intact_cmds == 0:
        assert v.vehicle.n_yc_g == n_yc0


TC_WORDS = ["delay", "loss", "random", "state", "gemodel", "duplicate", "reorder", "gap", "corrupt", "rate",
            "limit", "distribution", "normal", "pareto", "paretonormal", "uniform", "ecn", "slot", "seed"]
TC_VALUES = ["250ms", "0", "-1ms", "1e309ms", "nan%", "inf", "5%", "100%", "101%", "-5%", "1mbit", "10bps", "3",
             "-3", "2.147s", "3s", "1e-9us", "ms", "%", "0x10", "1_000", "٣ms", "∞", ""]


@settings(max_examples=1500, deadline=None)
@given(st.one_of(st.lists(st.sampled_from(TC_WORDS + TC_VALUES), max_size=12).map(" ".join), st.text(max_size=80)))
def test_parse_tc_raises_only_value_error(text):
    try:
        spec = parse_tc(text)
    except ValueError:
        return
    assert spec.delay_s >= 0 and spec.jitter_s >= 0 and math.isfinite(spec.delay_s)


@settings(max_examples=500, deadline=None)
@given(st.floats(-2.0, 8.0), st.floats(120.0, 400.0), st.floats(-1.0, 1.0))
def test_carrier_round_trip(n_yc, V, gamma):
    q = n_yc_to_pitch_rate(n_yc, V, gamma)
    assert pitch_rate_to_n_yc(q, V, gamma) == pytest.approx(n_yc, abs=1e-12)


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True, allow_infinity=True),
       st.floats(allow_nan=True, allow_infinity=True))
def test_carrier_raises_value_error_only(n_yc, V, gamma):
    """Any float in: a float out, or ValueError (V <= 0, cos of an infinity) — nothing else."""
    for fn in (n_yc_to_pitch_rate, pitch_rate_to_n_yc):
        try:
            assert isinstance(fn(n_yc, V, gamma), float)
        except ValueError:
            pass
        if V <= 0:
            with pytest.raises(ValueError):
                fn(n_yc, V, 0.0)
