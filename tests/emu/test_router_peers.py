"""What a ground station that does not know the emulator reads of it (MAVProxy, QGroundControl,
behind a router): the modes by name through the standard modes protocol and by numbers no other
table claims, FTP refused at once, and a SYS_STATUS that reports no fault it does not have.
docs/protocol.md, "Modes by name", "FTP" and "Telemetry"."""

from __future__ import annotations

import math
import os
import struct
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mv
from pymavlink.dialects.v20 import development as dev

from rps_gcs.mavlink.modes import RPS_MODES, mode_name
from rps_vehicle_emu.emu.config import load_emu_config
from rps_vehicle_emu.emu.ftp import HEADER
from rps_vehicle_emu.emu.modes import Mode
from rps_vehicle_emu.emu.personalities import make_emulated_vehicle
from rps_vehicle_emu.emu.standard_modes import CURRENT_MODE_INTERVAL_S
from rps_gcs.mavlink.carrier import TYPE_MASK_PITCH_RATE_ONLY
from tests.support.mav_peer import MavPeer

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # after MAVLINK20: mavutil reads it at import

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "emu.toml"
RATE_HZ = 500


def make_core(personality: str = "rps"):
    cfg = load_emu_config(CONFIG, ["uncertainty.enabled=false", f"personality={personality}"])
    return make_emulated_vehicle(cfg.file, cfg.airframe)


class Peer(MavPeer):
    """A ground station on the development dialect (it has AVAILABLE_MODES and CURRENT_MODE)."""

    def __init__(self, sysid: int = 255, compid: int = 190):
        super().__init__(sysid, compid, dev)

    def request(self, msg_id: int, param2: float = 0.0) -> bytes:
        return self.frame(self.mav.command_long_encode(1, 1, mv.MAV_CMD_REQUEST_MESSAGE, 0, msg_id, param2,
                                                       0, 0, 0, 0, 0))

    def ftp(self, opcode: int, seq: int = 7, session: int = 3, target_system: int = 1) -> bytes:
        head = HEADER.pack(seq, session, opcode, 5, 0, 0, 0, 0) + b"@PARA"
        payload = list(head) + [0] * (251 - len(head))
        return self.frame(self.mav.file_transfer_protocol_encode(0, target_system, 1, payload))


def exchange(core, peer: Peer, t_s: float, datagram: bytes) -> list:
    core.receive(t_s, datagram)
    return peer.parse(core.poll(t_s))


def of_type(msgs, name):
    return [m for m in msgs if m.get_type() == name]


def acks(msgs):
    return [(m.command, m.result) for m in of_type(msgs, "COMMAND_ACK")]


# ---------------------------------------------------------------- the mode numbers


def test_the_mode_numbers_are_the_stations_and_no_other_autopilots():
    assert {int(m): m.name for m in Mode} == RPS_MODES  # one table, read by both sides
    plane_names = set(mavutil.mode_mapping_bynumber(mv.MAV_TYPE_FIXED_WING).values())
    for number, name in RPS_MODES.items():
        hb = mv.MAVLink_heartbeat_message(mv.MAV_TYPE_FIXED_WING, mv.MAV_AUTOPILOT_GENERIC, 153, number, 4, 3)
        # what MAVProxy 1.8.75 prints (mavutil.mode_string_v10): a number, not an ArduPlane mode
        assert mavutil.mode_string_v10(hb) == f"Mode({number})" and mavutil.mode_string_v10(hb) not in plane_names
        assert mode_name(mv.MAV_AUTOPILOT_GENERIC, number) == name  # the station's reading
        assert mode_name(mv.MAV_AUTOPILOT_PX4, number) == f"mode {number}"  # and no PX4 main mode


def test_the_dialect_still_lacks_the_standard_modes_messages():
    # built from the development dialect because pymavlink's common has none of them yet (the
    # emulator's module docstring); when it does, build them from common instead
    assert dev.MAVLINK_MSG_ID_AVAILABLE_MODES not in mv.mavlink_map
    assert dev.MAVLINK_MSG_ID_CURRENT_MODE not in mv.mavlink_map


# ---------------------------------------------------------------- AVAILABLE_MODES, CURRENT_MODE


def test_available_modes_names_every_mode_as_qgroundcontrol_asks_for_them():
    core, peer = make_core(), Peer()
    core.poll(0.002)
    msgs = exchange(core, peer, 0.004, peer.request(dev.MAVLINK_MSG_ID_AVAILABLE_MODES, 0))
    modes = of_type(msgs, "AVAILABLE_MODES")
    assert [(m.mode_index, m.custom_mode, m.mode_name) for m in modes] == \
        [(1, Mode.HOLD, "HOLD"), (2, Mode.REMOTE, "REMOTE"), (3, Mode.FAILSAFE, "FAILSAFE")]
    assert all(m.number_modes == 3 and m.standard_mode == dev.MAV_STANDARD_MODE_NON_STANDARD
               and m.properties == dev.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE for m in modes)
    assert acks(msgs) == [(mv.MAV_CMD_REQUEST_MESSAGE, mv.MAV_RESULT_ACCEPTED)]
    # QGroundControl asks by index, one at a time (StandardModes::requestMode)
    msgs = exchange(core, peer, 0.006, peer.request(dev.MAVLINK_MSG_ID_AVAILABLE_MODES, 2))
    assert [(m.mode_index, m.mode_name) for m in of_type(msgs, "AVAILABLE_MODES")] == [(2, "REMOTE")]
    for bad in (4, -1, 1.5, math.nan, math.inf):
        msgs = exchange(core, peer, 0.008, peer.request(dev.MAVLINK_MSG_ID_AVAILABLE_MODES, bad))
        assert not of_type(msgs, "AVAILABLE_MODES")
        assert acks(msgs) == [(mv.MAV_CMD_REQUEST_MESSAGE, mv.MAV_RESULT_DENIED)], bad


def run(core, peer: Peer, t0_s: float, t1_s: float, command_until_s: float = -1.0) -> list:
    """Poll at the plant rate over (t0, t1]; a pitch-rate command every 20 ms up to ``command_until_s``."""
    out = []
    for k in range(round(t0_s * RATE_HZ) + 1, round(t1_s * RATE_HZ) + 1):
        t = k / RATE_HZ
        if t <= command_until_s and k % 10 == 0:
            core.receive(t, peer.frame(peer.mav.set_attitude_target_encode(
                0, 1, 1, TYPE_MASK_PITCH_RATE_ONLY, [1, 0, 0, 0], 0.0, 0.0, 0.0, 0.0)))
        out += [(t, m) for m in peer.parse(core.poll(t))]
    return out


def test_current_mode_every_two_seconds_and_at_once_on_a_change():
    core, peer = make_core(), Peer()
    # HOLD 0-4 s, REMOTE from the first command at 4 s, FAILSAFE 1 s after the last one (6 s)
    sent = run(core, peer, 0.0, 10.0, command_until_s=6.0)
    reports = [(t, m.custom_mode, m.intended_custom_mode) for t, m in sent if m.get_type() == "CURRENT_MODE"]
    t_remote = next(t for t, m in sent if m.get_type() == "HEARTBEAT" and m.custom_mode == Mode.REMOTE)
    t_failsafe = next(t for t, m in sent if m.get_type() == "HEARTBEAT" and m.custom_mode == Mode.FAILSAFE)
    assert (t_remote, Mode.REMOTE, Mode.REMOTE) in reports  # with the HEARTBEAT that announces it
    assert (t_failsafe, Mode.FAILSAFE, Mode.REMOTE) in reports  # the station's mode was REMOTE
    assert all(intended == 0 for t, mode, intended in reports if mode == Mode.HOLD)  # nothing commanded yet
    gaps = [b[0] - a[0] for a, b in zip(reports, reports[1:])]
    assert max(gaps) == pytest.approx(CURRENT_MODE_INTERVAL_S, abs=1.5 / RATE_HZ)
    assert len(reports) == 5 + 2  # 0, 2, 4 s (+ REMOTE at 4.02 s), 6.02, 7.02 (FAILSAFE), 9.02 s
    msgs = exchange(core, peer, 10.002, peer.request(dev.MAVLINK_MSG_ID_CURRENT_MODE))
    assert [m.custom_mode for m in of_type(msgs, "CURRENT_MODE")] == [Mode.FAILSAFE]


def test_the_ardupilot_personality_names_its_modes_by_number_only():
    core, peer = make_core("ardupilot"), Peer()
    sent = run(core, peer, 0.0, 3.0)
    assert not [m for _, m in sent if m.get_type() in ("CURRENT_MODE", "AVAILABLE_MODES")]
    msgs = exchange(core, peer, 3.002, peer.request(dev.MAVLINK_MSG_ID_AVAILABLE_MODES, 0))
    assert acks(msgs) == [(mv.MAV_CMD_REQUEST_MESSAGE, mv.MAV_RESULT_UNSUPPORTED)]


# ---------------------------------------------------------------- FTP


@pytest.mark.parametrize("personality", ["rps", "ardupilot"])
def test_an_ftp_request_gets_a_nak_at_once_not_a_time_out(personality):
    core, peer = make_core(personality), Peer(sysid=254, compid=191)  # MAVProxy's ids, say
    core.poll(0.002)
    msgs = exchange(core, peer, 0.004, peer.ftp(mv.MAV_FTP_OPCODE_OPENFILERO, seq=7, session=3))
    (reply,) = of_type(msgs, "FILE_TRANSFER_PROTOCOL")
    assert (reply.target_system, reply.target_component) == (254, 191)
    seq, session, opcode, size, req_opcode, burst, _, offset = HEADER.unpack_from(bytes(reply.payload))
    assert (seq, session, opcode, size, req_opcode) == (8, 3, mv.MAV_FTP_OPCODE_NAK, 1, mv.MAV_FTP_OPCODE_OPENFILERO)
    assert reply.payload[HEADER.size] == mv.MAV_FTP_ERR_UNKNOWNCOMMAND
    assert core.counters.ftp_refused == 1
    # the sequence number wraps as a uint16; every opcode gets its NAK
    msgs = exchange(core, peer, 0.006, peer.ftp(mv.MAV_FTP_OPCODE_TERMINATESESSION, seq=65535))
    assert struct.unpack_from("<H", bytes(of_type(msgs, "FILE_TRANSFER_PROTOCOL")[0].payload))[0] == 0


def test_ftp_replies_and_requests_for_others_are_not_answered():
    core, peer = make_core(), Peer()
    core.poll(0.002)
    for datagram in (peer.ftp(mv.MAV_FTP_OPCODE_NAK), peer.ftp(mv.MAV_FTP_OPCODE_ACK),
                     peer.ftp(mv.MAV_FTP_OPCODE_OPENFILERO, target_system=42)):
        assert not of_type(exchange(core, peer, 0.004, datagram), "FILE_TRANSFER_PROTOCOL")
    assert core.counters.ftp_refused == 0 and core.counters.rx_not_for_us == 1


# ---------------------------------------------------------------- SYS_STATUS


def test_sys_status_reports_no_fault_in_what_the_vehicle_does_not_have(monkeypatch):
    core, peer = make_core(), Peer()
    (status,) = of_type(peer.parse(core.poll(0.002)), "SYS_STATUS")
    fence = mv.MAV_SYS_STATUS_GEOFENCE
    assert not status.onboard_control_sensors_present & fence  # no fence ...
    assert status.onboard_control_sensors_health & fence  # ... so none breached (MAVProxy: "fence breach")
    present = status.onboard_control_sensors_present
    assert status.onboard_control_sensors_health & present == present  # the sensors it has: healthy
    assert not status.onboard_control_sensors_health & mv.MAV_SYS_STATUS_EXTENSION_USED
    monkeypatch.setattr(core.vehicle, "is_finite", lambda: False)  # a diverged plant: its sensors say so
    health = core.telemetry.sys_status().onboard_control_sensors_health
    assert health & present == 0 and health & fence
