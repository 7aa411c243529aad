"""Issue 11: hostile input to the emulator's MAVLink core (no sockets): non-finite values,
interval requests, reply floods, authority parameters and signed replays across channels."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mv

from rps_gcs.mavlink.carrier import TYPE_MASK_PITCH_RATE_ONLY
from rps_gcs.mavlink.endpoint import GcsEndpoint
from rps_gcs.mavlink.finite import has_non_finite_field
from rps_vehicle_emu.emu.config import load_emu_config
from rps_vehicle_emu.emu.personalities import make_emulated_vehicle
from rps_vehicle_emu.emu.streams import STREAMS
from rps_vehicle_emu.vehicle.model import GAMMA
from tests.support.mav_peer import MavPeer

STREAM_BUDGET_HZ = 1000.0  # rps_vehicle_emu.emu.streams.STREAM_BUDGET_HZ (a literal: the test must run on old code)
CONFIG = Path(__file__).resolve().parents[2] / "configs" / "emu.toml"
UNIX0 = 1.75e9
KEY = hashlib.sha256(b"rps hostile test").digest()
NAN, INF = float("nan"), float("inf")


def make_core(*sets: str, key: bytes | None = None):
    cfg = load_emu_config(CONFIG, ["uncertainty.enabled=false", *sets])
    return make_emulated_vehicle(cfg.file, cfg.airframe, boot_unix_s=UNIX0, signing_key=key)


class Gcs(MavPeer):
    def interval(self, msg_id: float, interval_us: float) -> bytes:
        return self.frame(self.mav.command_long_encode(1, 1, mv.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id,
                                                       interval_us, 0, 0, 0, 0, 0))


def of_type(msgs, kind):
    return [m for m in msgs if m.get_type() == kind]


def test_a_diverged_plant_puts_no_non_finite_value_on_the_wire():
    core, gcs = make_core(), Gcs()
    core.poll(0.1)
    core.vehicle.x[GAMMA] = NAN
    sent = []
    for k in range(1, 600):
        sent += core.poll(0.1 + k * 0.002)
    msgs = gcs.parse(sent)
    assert msgs and not any(has_non_finite_field(m) for m in msgs)
    assert core.counters.tx_non_finite > 0
    assert of_type(msgs, "HEARTBEAT")  # what carries no float still goes out


def test_a_non_finite_nyc_log_value_is_not_kept():
    core, gcs = make_core(), Gcs()
    core.receive(0.1, gcs.frame(gcs.mav.named_value_float_encode(0, b"NYC", NAN)))
    assert core.last_nyc_logged is None and core.counters.nyc_logged == 0


@pytest.mark.parametrize("interval_us", [NAN, INF, -INF, 3e38, 20e6, 100.0])
def test_set_message_interval_refuses_values_out_of_range(interval_us):
    core, gcs = make_core(), Gcs()
    before = {k: core.interval_s(k) for k in STREAMS}
    for msg_id in (mv.MAVLINK_MSG_ID_HEARTBEAT, mv.MAVLINK_MSG_ID_ATTITUDE):
        core.receive(0.1, gcs.interval(msg_id, interval_us))
    acks = of_type(gcs.parse(core.poll(0.1)), "COMMAND_ACK")
    assert [a.result for a in acks] == [mv.MAV_RESULT_DENIED] * 2
    assert {k: core.interval_s(k) for k in STREAMS} == before
    core.receive(0.2, gcs.frame(gcs.mav.command_long_encode(1, 1, mv.MAV_CMD_GET_MESSAGE_INTERVAL, 0,
                                                            mv.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0)))
    assert of_type(gcs.parse(core.poll(0.2)), "MESSAGE_INTERVAL")
    hb = of_type(gcs.parse(core.poll(1.5)), "HEARTBEAT")
    assert hb  # the heartbeat never goes off


@pytest.mark.parametrize("param1", [NAN, INF, 1e30, -5.0])
def test_a_nonsense_message_id_is_answered_not_raised(param1):
    core, gcs = make_core(), Gcs()
    core.receive(0.1, gcs.interval(param1, 10_000))
    (ack,) = of_type(gcs.parse(core.poll(0.1)), "COMMAND_ACK")
    assert ack.result == mv.MAV_RESULT_UNSUPPORTED and core.counters.rx_bad == 0


def test_all_streams_together_stay_inside_the_budget():
    core, gcs = make_core(), Gcs()
    core.receive(0.1, b"".join(gcs.interval(msg_id, 2000) for msg_id in STREAMS))  # one datagram, 11 asks
    acks = of_type(gcs.parse(core.poll(0.1)), "COMMAND_ACK")
    assert any(a.result == mv.MAV_RESULT_DENIED for a in acks)
    total_hz = sum(1.0 / iv for iv in (core.interval_s(k) for k in STREAMS) if iv is not None)
    assert total_hz <= STREAM_BUDGET_HZ + 1e-6
    frames = []
    for k in range(1, 501):
        frames += core.poll(0.1 + k * 0.002)
    assert len(frames) <= STREAM_BUDGET_HZ * 1.0 + 50
    # the same budget holds through the SR_*_HZ parameters
    core.receive(1.2, gcs.frame(gcs.mav.param_set_encode(1, 1, b"SR_RAW_IMU_HZ", 500.0, mv.MAV_PARAM_TYPE_REAL32)))
    gcs.parse(core.poll(1.2))
    total_hz = sum(1.0 / iv for iv in (core.interval_s(k) for k in STREAMS) if iv is not None)
    assert total_hz <= STREAM_BUDGET_HZ + 1e-6


def test_a_param_set_flood_from_a_stranger_is_not_echoed_as_a_statustext_flood():
    core, stranger = make_core(), Gcs(sysid=7)
    texts = 0
    for k in range(2000):  # 2000 refusals in 10 s
        t = 0.1 + k * 0.005
        core.receive(t, stranger.frame(stranger.mav.param_set_encode(1, 1, b"FS_TIMEOUT_S", 0.2, 9)))
        texts += len(of_type(stranger.parse(core.poll(t)), "STATUSTEXT"))
    assert core.counters.params_refused == 2000
    assert texts <= 5 + 11  # the burst, then 1/s
    assert core.counters.replies_suppressed >= 1980


def test_parameter_lists_are_rate_limited():
    core, gcs = make_core(), Gcs(sysid=7)
    values = 0
    for k in range(100):  # 100 list requests in 1 s: each would be answered with every parameter
        t = 0.1 + k * 0.01
        core.receive(t, gcs.frame(gcs.mav.param_request_list_encode(1, 1)))
        values += len(of_type(gcs.parse(core.poll(t)), "PARAM_VALUE"))
    assert values <= 3 * len(core.params)


def test_gcs_sysid_is_not_settable_over_an_unsigned_link():
    core, gcs = make_core(), Gcs()  # the real GCS's (255, 190), spoofable when unsigned
    core.receive(0.1, gcs.frame(gcs.mav.param_set_encode(1, 1, b"GCS_SYSID", 77.0, mv.MAV_PARAM_TYPE_REAL32)))
    msgs = gcs.parse(core.poll(0.1))
    assert core.gcs_sysid == 255 and core.counters.params_refused == 1
    assert any("signed" in m.text for m in of_type(msgs, "STATUSTEXT"))
    # a safety parameter the GCS may set unsigned is announced
    core.receive(0.2, gcs.frame(gcs.mav.param_set_encode(1, 1, b"FS_TIMEOUT_S", 2.0, mv.MAV_PARAM_TYPE_REAL32)))
    texts = [m.text for m in of_type(gcs.parse(core.poll(0.2)), "STATUSTEXT")]
    assert core.params["FS_TIMEOUT_S"] == 2.0 and any("FS_TIMEOUT_S set to 2" in t for t in texts)


def test_gcs_sysid_is_settable_signed_and_announced():
    core = make_core(key=KEY)
    ep = GcsEndpoint(target_system=1, signing_key=KEY, unix_at_zero_s=UNIX0)
    ep.send(0.1, ep.tx.param_set_encode(1, 1, b"GCS_SYSID", 77.0, mv.MAV_PARAM_TYPE_REAL32))
    for fr in ep.take_frames():
        core.receive(0.1, fr)
    events = []
    for fr in core.poll(0.1):
        events += ep.receive(0.1, fr)
    assert core.gcs_sysid == 77
    assert any("GCS_SYSID set to 77" in getattr(e, "text", "") for e in events)


def test_a_signed_frame_replayed_on_another_channel_is_refused():
    """One replay table per process: a new TCP client starts with no signing streams of its own."""
    core = make_core(key=KEY)
    ep = GcsEndpoint(target_system=1, signing_key=KEY, unix_at_zero_s=UNIX0)
    ep.send(0.1, ep.tx.set_attitude_target_encode(0, 1, 1, TYPE_MASK_PITCH_RATE_ONLY, [1, 0, 0, 0], 0, 0.01, 0, 0))
    (genuine,) = ep.take_frames()
    core.receive(0.1, genuine, channel="udp")
    assert core.counters.commands_accepted == 1
    core.receive_stream(0.2, genuine, channel="tcp:1")
    core.close_channel("tcp:1")
    core.receive_stream(0.3, genuine, channel="tcp:2")
    assert core.counters.commands_accepted == 1 and core.signing_counters.rejected_replay == 2


def test_a_restarted_emulator_refuses_what_it_accepted_before(tmp_path):
    """Issue 11, item 2: the replay table survives a restart (saved by the process, restored
    at start); without it a replay within signing's 60 s new-stream window was accepted."""
    from rps_gcs.connection import parse_connection
    from rps_vehicle_emu.emu.process import EmuProcess
    from rps_vehicle_emu.link.delay import FixedDelay

    state = tmp_path / "key.streams.json"
    ep = GcsEndpoint(target_system=1, signing_key=KEY, unix_at_zero_s=UNIX0)
    ep.send(0.1, ep.tx.set_attitude_target_encode(0, 1, 1, TYPE_MASK_PITCH_RATE_ONLY, [1, 0, 0, 0], 0, 0.01, 0, 0))
    (genuine,) = ep.take_frames()
    first = make_core(key=KEY)
    shell = EmuProcess(first, parse_connection("udpin:127.0.0.1:0"), lambda ch: FixedDelay(0.0), FixedDelay(0.0),
                       clock=lambda: 0.0, signing_state=state, log=lambda line: None)
    first.receive(0.1, genuine)
    assert first.counters.commands_accepted == 1
    shell.save_signing_state()
    restarted = make_core(key=KEY)  # same boot clock: the frame is well inside the 60 s window
    shell2 = EmuProcess(restarted, parse_connection("udpin:127.0.0.1:0"), lambda ch: FixedDelay(0.0),
                        FixedDelay(0.0), clock=lambda: 0.0, signing_state=state, log=lambda line: None)
    shell2.load_signing_state()
    restarted.receive(0.2, genuine)
    assert restarted.counters.commands_accepted == 0 and restarted.signing_counters.rejected_replay == 1
    ep.send(0.3, ep.tx.set_attitude_target_encode(0, 1, 1, TYPE_MASK_PITCH_RATE_ONLY, [1, 0, 0, 0], 0, 0.01, 0, 0))
    for fr in ep.take_frames():  # the station's next frame is newer: accepted
        restarted.receive(0.3, fr)
    assert restarted.counters.commands_accepted == 1
