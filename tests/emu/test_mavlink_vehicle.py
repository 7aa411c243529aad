"""The emulator's MAVLink core, without sockets: fake time in, frames out."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mv

from rps_gcs.constants import G_MPS2
from rps_gcs.mavlink.carrier import TYPE_MASK_PITCH_RATE_ONLY, n_yc_to_pitch_rate, pitch_rate_to_n_yc
from rps_gcs.mavlink.modes import mode_name
from rps_vehicle_emu.emu.config import load_emu_config
from rps_vehicle_emu.emu.modes import FAILSAFE_TRANSITIONS, FsEvent, Mode
from rps_vehicle_emu.emu.personalities import make_emulated_vehicle
from tests.support.mav_peer import MavPeer

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "emu.toml"
RATE_HZ = 500


def make_core(*overrides: str):
    cfg = load_emu_config(CONFIG, ["uncertainty.enabled=false", *overrides])
    return make_emulated_vehicle(cfg.file, cfg.airframe)


class Gcs(MavPeer):
    """The test's side of the link: packs frames as sysid/compid and parses the replies."""

    def pitch_rate(self, q_radps: float, target_system: int = 1) -> bytes:
        return self.frame(self.mav.set_attitude_target_encode(0, target_system, 1, TYPE_MASK_PITCH_RATE_ONLY,
                                                             [1, 0, 0, 0], 0.0, q_radps, 0.0, 0.0))

    def command_long(self, command: int, *params: float) -> bytes:
        p = list(params) + [0.0] * (7 - len(params))
        return self.frame(self.mav.command_long_encode(1, 1, command, 0, *p))


def run(core, gcs: Gcs, t0_s: float, t1_s: float) -> list:
    """Poll the core at the plant rate over [t0, t1) and return every message it sent."""
    out = []
    for k in range(round(t0_s * RATE_HZ) + 1, round(t1_s * RATE_HZ) + 1):
        out += gcs.parse(core.poll(k / RATE_HZ))
    return out


def of_type(msgs, name):
    return [m for m in msgs if m.get_type() == name]


def test_heartbeat_says_fixed_wing_autopilot_with_documented_mode():
    core, gcs = make_core(), Gcs()
    (hb,) = of_type(gcs.parse(core.poll(0.002)), "HEARTBEAT")
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.type == mv.MAV_TYPE_FIXED_WING
    assert hb.autopilot == mv.MAV_AUTOPILOT_GENERIC != mv.MAV_AUTOPILOT_INVALID
    for flag in (mv.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mv.MAV_MODE_FLAG_GUIDED_ENABLED,
                 mv.MAV_MODE_FLAG_SAFETY_ARMED):
        assert hb.base_mode & flag
    assert hb.custom_mode == Mode.HOLD and mode_name(hb.autopilot, hb.custom_mode) == "HOLD"
    assert hb.mavlink_version == 3


def test_level_trim_telemetry_units_and_signs():
    core, gcs = make_core(), Gcs()
    msgs = run(core, gcs, 0.0, 1.0)
    trim_alpha = core.vehicle.trim.alpha_rad
    att = of_type(msgs, "ATTITUDE")[-1]
    assert att.pitch == pytest.approx(trim_alpha, abs=1e-4)  # gamma = 0: pitch = alpha
    assert att.roll == 0.0 and att.yaw == 0.0
    imu = of_type(msgs, "SCALED_IMU")[-1]
    assert imu.zacc == pytest.approx(-1000, abs=3)  # specific force, FRD: level flight reads -1 g
    assert imu.xacc == pytest.approx(1000 * math.sin(trim_alpha), abs=3)
    hr = of_type(msgs, "HIGHRES_IMU")[-1]
    assert hr.zacc == pytest.approx(-G_MPS2 * math.cos(trim_alpha), abs=0.03)  # m/s^2
    gpi = of_type(msgs, "GLOBAL_POSITION_INT")[-1]
    assert gpi.vx == pytest.approx(24600, abs=5) and abs(gpi.vz) <= 1  # cm/s
    assert gpi.alt == pytest.approx(8_000_000, abs=50)  # mm
    assert gpi.lat > 473977420  # flying north from the start point
    hud = of_type(msgs, "VFR_HUD")[-1]
    assert hud.airspeed == pytest.approx(246.0, abs=0.1) and hud.alt == pytest.approx(8000.0, abs=0.1)
    assert att.time_boot_ms == 1000  # stamped with the vehicle clock


def test_climb_sign_after_a_pull_up():
    core, gcs = make_core(), Gcs()
    run(core, gcs, 0.0, 0.1)
    for k in range(1, 301):  # 1.5 g for 1.5 s, streamed at 200 Hz
        t = 0.1 + k * 0.005
        x = core.vehicle.x
        core.receive(t, gcs.pitch_rate(n_yc_to_pitch_rate(1.5, x[0], x[2])))
        core.poll(t)
    msgs = run(core, gcs, 1.6, 2.1)
    hud, gpi, lpn = of_type(msgs, "VFR_HUD")[-1], of_type(msgs, "GLOBAL_POSITION_INT")[-1], \
        of_type(msgs, "LOCAL_POSITION_NED")[-1]
    assert hud.climb > 5.0  # up is positive
    assert gpi.vz < -500  # NED: climbing is negative vz, cm/s
    assert lpn.vz < -5.0 and lpn.z < 0.0
    assert of_type(msgs, "ATTITUDE")[-1].pitch > core.vehicle.trim.alpha_rad + 0.02


def test_set_message_interval_changes_emitted_rate_and_acks():
    core, gcs = make_core(), Gcs()
    assert len(of_type(run(core, gcs, 0.0, 2.0), "ATTITUDE")) == pytest.approx(100, abs=2)  # 50 Hz default
    core.receive(2.0, gcs.command_long(mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_ATTITUDE, 5000))
    msgs = run(core, gcs, 2.0, 4.0)
    (ack,) = of_type(msgs, "COMMAND_ACK")
    assert ack.command == mv.MAV_CMD_SET_MESSAGE_INTERVAL and ack.result == mv.MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == (255, 190)
    assert len(of_type(msgs, "ATTITUDE")) == pytest.approx(400, abs=2)  # 200 Hz
    core.receive(4.0, gcs.command_long(mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_ATTITUDE, -1))
    assert not of_type(run(core, gcs, 4.0, 5.0), "ATTITUDE")
    core.receive(5.0, gcs.command_long(mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_ATTITUDE, 100))
    (ack,) = of_type(run(core, gcs, 5.0, 5.01), "COMMAND_ACK")
    assert ack.result == mv.MAV_RESULT_DENIED  # 10 kHz: faster than the plant
    core.receive(5.01, gcs.command_long(mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAVLINK_MSG_ID_ATTITUDE, 0))
    assert len(of_type(run(core, gcs, 5.01, 6.01), "ATTITUDE")) == pytest.approx(50, abs=2)  # default again
    core.receive(6.01, gcs.command_long(mv.MAV_CMD_REQUEST_MESSAGE, mv.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    msgs = run(core, gcs, 6.01, 6.02)
    assert of_type(msgs, "AUTOPILOT_VERSION")[0].capabilities & mv.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert of_type(msgs, "COMMAND_ACK")[0].result == mv.MAV_RESULT_ACCEPTED


def test_timesync_reply_mirrors_ts1_and_stamps_own_clock():
    core, gcs = make_core(), Gcs()
    core.receive(1.234, gcs.frame(gcs.mav.timesync_encode(0, 987654321)))
    (ts,) = of_type(gcs.parse(core.poll(1.234)), "TIMESYNC")
    assert ts.ts1 == 987654321
    assert ts.tc1 == 1_234_000_000  # ns since boot at reception
    core.receive(1.3, gcs.frame(gcs.mav.timesync_encode(5, 6)))  # a reply, not a request: no answer
    assert not of_type(gcs.parse(core.poll(1.3)), "TIMESYNC")


def test_param_protocol_list_read_set():
    core, gcs = make_core(), Gcs()
    core.receive(0.1, gcs.frame(gcs.mav.param_request_list_encode(1, 1)))
    values = of_type(gcs.parse(core.poll(0.1)), "PARAM_VALUE")
    count = values[0].param_count
    assert len(values) == count >= 10
    assert sorted(v.param_index for v in values) == list(range(count))
    by_name = {v.param_id: v for v in values}
    assert by_name["FS_TIMEOUT_S"].param_value == pytest.approx(1.0)
    assert by_name["GCS_SYSID"].param_value == 255
    assert by_name["SR_ATTITUDE_HZ"].param_value == pytest.approx(50.0)
    assert all(v.param_type == mv.MAV_PARAM_TYPE_REAL32 for v in values)

    core.receive(0.2, gcs.frame(gcs.mav.param_request_read_encode(1, 1, b"FS_TIMEOUT_S", -1)))
    (v,) = of_type(gcs.parse(core.poll(0.2)), "PARAM_VALUE")
    assert v.param_id == "FS_TIMEOUT_S" and v.param_index == by_name["FS_TIMEOUT_S"].param_index

    core.receive(0.3, gcs.frame(gcs.mav.param_set_encode(1, 1, b"SR_ATTITUDE_HZ", 100.0, mv.MAV_PARAM_TYPE_REAL32)))
    (v,) = of_type(gcs.parse(core.poll(0.3)), "PARAM_VALUE")
    assert v.param_value == pytest.approx(100.0)
    assert core.interval_s(mv.MAVLINK_MSG_ID_ATTITUDE) == pytest.approx(0.01)

    core.receive(0.4, gcs.frame(gcs.mav.param_set_encode(1, 1, b"FS_TIMEOUT_S", -3.0, mv.MAV_PARAM_TYPE_REAL32)))
    msgs = gcs.parse(core.poll(0.4))
    assert of_type(msgs, "PARAM_VALUE")[0].param_value == pytest.approx(1.0)  # refused: value unchanged
    assert of_type(msgs, "STATUSTEXT") and core.counters.params_refused == 1

    other = Gcs(sysid=42)
    core.receive(0.5, other.frame(other.mav.param_set_encode(1, 1, b"GCS_SYSID", 42.0, mv.MAV_PARAM_TYPE_REAL32)))
    assert of_type(gcs.parse(core.poll(0.5)), "PARAM_VALUE")[0].param_value == 255  # only the GCS may


def test_commands_from_wrong_sysid_or_target_are_rejected_and_counted():
    core, gcs, intruder = make_core(), Gcs(), Gcs(sysid=42)
    core.receive(0.1, intruder.pitch_rate(0.05))
    core.receive(0.1, gcs.pitch_rate(0.05, target_system=7))
    bad_mask = gcs.frame(gcs.mav.set_attitude_target_encode(0, 1, 1, 0xFF, [1, 0, 0, 0], 0, 0.05, 0, 0))
    core.receive(0.1, bad_mask)
    c = core.counters
    assert c.commands_rejected == {"wrong_source": 1, "wrong_target": 1, "pitch_rate_ignored": 1}
    assert c.commands_accepted == 0 and core.mode is Mode.HOLD
    assert core.vehicle.n_yc_g == pytest.approx(1.0)
    core.receive(0.2, gcs.pitch_rate(50.0))  # absurd rate: accepted, clamped to the structural limit
    assert core.vehicle.n_yc_g == core.limits.n_yc_max_g and c.commands_clamped == 1


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(min_size=0, max_size=300), min_size=1, max_size=20))
def test_garbage_is_counted_never_raises(datagrams):
    core, gcs = _GARBAGE_CORE, Gcs()
    t = _GARBAGE_CORE.t_s
    before = core.counters.rx_bad_datagrams
    for d in datagrams:
        t += 0.002
        core.receive(t, d)
        core.receive_stream(t, d, "tcp-fuzz")
    bad = sum(1 for d in datagrams if d)
    assert core.counters.rx_bad_datagrams - before >= bad * 0.9  # (a random datagram is ~never a frame)
    core.receive(t, gcs.frame(gcs.mav.timesync_encode(0, 77)))  # still answering
    assert of_type(gcs.parse(core.poll(t)), "TIMESYNC")[0].ts1 == 77


_GARBAGE_CORE = make_core()


def test_failsafe_table_enters_after_timeout_and_clears_on_command():
    assert FAILSAFE_TRANSITIONS[Mode.REMOTE][FsEvent.TIMEOUT] is Mode.FAILSAFE
    core, gcs = make_core("failsafe.timeout_s=0.5"), Gcs()
    core.receive(0.1, gcs.pitch_rate(0.02))
    msgs = run(core, gcs, 0.0, 0.59)
    assert core.mode is Mode.REMOTE and core.vehicle.n_yc_g > 1.1
    assert of_type(msgs, "HEARTBEAT")[-1].custom_mode == Mode.REMOTE
    msgs = run(core, gcs, 0.59, 0.62)
    assert core.mode is Mode.FAILSAFE and core.counters.failsafe_entries == 1
    assert core.vehicle.n_yc_g == 1.0
    (text,) = of_type(msgs, "STATUSTEXT")
    assert text.text == "failsafe: no command for 0.5 s, holding 1 g"
    assert text.severity == mv.MAV_SEVERITY_WARNING
    hb = of_type(msgs, "HEARTBEAT")[-1]
    assert hb.custom_mode == Mode.FAILSAFE and hb.system_status == mv.MAV_STATE_CRITICAL
    core.receive(1.0, gcs.pitch_rate(0.0))
    msgs = run(core, gcs, 1.0, 1.1)
    assert core.mode is Mode.REMOTE and core.counters.failsafe_exits == 1
    assert "failsafe cleared" in of_type(msgs, "STATUSTEXT")[0].text


def test_round_trip_n_yc_pitch_rate_n_yc(capsys):
    """The carrier: station maps n_yc -> q with (V, gamma); the vehicle inverts with its own.
    Exact in float64 when they agree; float32 on the wire costs ~1e-7 relative in q."""
    core, gcs = make_core(), Gcs()
    core.poll(0.1)
    V, gamma = core.vehicle.x[0], core.vehicle.x[2]
    rng = np.random.default_rng(0)
    err64, err32 = 0.0, 0.0
    for n_yc in rng.uniform(-1.5, 7.5, 200):
        q = n_yc_to_pitch_rate(n_yc, V, gamma)
        err64 = max(err64, abs(pitch_rate_to_n_yc(q, V, gamma) - n_yc))
        core.receive(0.1, gcs.pitch_rate(q))  # the same instant: the vehicle's V, gamma are the sender's
        err32 = max(err32, abs(core.vehicle.n_yc_g - n_yc))
    with capsys.disabled():
        print(f"\n[carrier] round trip |n_yc err| float64 {err64:.2e} g, through float32 SET_ATTITUDE_TARGET "
              f"{err32:.2e} g")
    assert err64 < 1e-12
    assert err32 < 1e-6
