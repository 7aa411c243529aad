"""The emulator's ArduPlane personality and MAVLink 2 signing, cores back to back (no sockets)."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.adapters import VehicleView
from rps_gcs.adapters.ardupilot import ArduPilotAdapter
from rps_gcs.mavlink import signing
from rps_gcs.mavlink.endpoint import GcsEndpoint, StatusText, VehicleHeartbeat
from rps_vehicle_emu.emu.config import load_emu_config
from rps_vehicle_emu.emu.modes import Mode
from rps_vehicle_emu.emu.personalities import make_emulated_vehicle

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "emu.toml"
UNIX0 = 1.75e9  # a fixed wall clock (2025), so the signing timestamps are deterministic
KEY = hashlib.sha256(b"rps test passphrase").digest()


def plane(*sets, key=None):
    cfg = load_emu_config(CONFIG, ["uncertainty.enabled=false", "personality=ardupilot", *sets])
    return make_emulated_vehicle(cfg.file, cfg.airframe, boot_unix_s=UNIX0, signing_key=key)


def exchange(core, ep, t0, t1, dt=0.02, command=None):
    """Run both ends from t0 to t1; ``command(t, ep)`` queues the station's messages each step."""
    events = []
    t = t0
    while t < t1 - 1e-9:
        t = round(t + dt, 6)
        if command is not None:
            command(t, ep)
        for fr in ep.take_frames():
            core.receive(t, fr)
        for fr in core.poll(t):
            events += ep.receive(t, fr)
    return events


def test_plane_personality_speaks_arduplane():
    core = plane()
    ep = GcsEndpoint()
    evs = exchange(core, ep, 0.0, 1.1)
    hb = [e for e in evs if isinstance(e, VehicleHeartbeat)]
    assert hb and hb[0].autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA and hb[0].custom_mode == 5  # FBWA
    ep.request_intervals(50.0, (mavlink.MAVLINK_MSG_ID_HIGHRES_IMU, mavlink.MAVLINK_MSG_ID_RAW_IMU))
    exchange(core, ep, 1.1, 1.6)
    assert ep.counters.by_type.get("HIGHRES_IMU", 0) == 0  # not in a default ArduPilot build
    assert ep.counters.by_type["RAW_IMU"] >= 20  # mG, like SCALED_IMU


def test_plane_follows_pitch_only_in_guided_and_times_out_to_level():
    core = plane("ardupilot.guid_timeout_s=1.0")
    ep = GcsEndpoint(target_system=1)
    ad = ArduPilotAdapter()
    view = VehicleView(1, 1, 246.0, 0.0, 0.0)

    def stream(t, e):
        for m in ad.command_frames(t, 1.3, view):
            e.send(t, m)

    exchange(core, ep, 0.0, 0.5, command=stream)
    assert core.counters.commands_rejected.get("not_guided", 0) > 10 and core.counters.commands_accepted == 0
    for m in ad.engage_frames(view):
        ep.send(0.5, m)
    evs = exchange(core, ep, 0.5, 2.0, command=stream)
    assert core.plane_mode == 15 and core.mode is Mode.REMOTE and core.counters.commands_accepted > 50
    assert core.forced_pitch_rad <= math.radians(20.0) + 1e-9
    # the station stops: a forced pitch lapses after GUID_TIMEOUT, the vehicle holds level 1 g
    evs = exchange(core, ep, 2.0, 3.3)
    texts = [e.text for e in evs if isinstance(e, StatusText)]
    assert any("timeout" in t for t in texts), texts
    assert core.mode is Mode.FAILSAFE and core.vehicle.n_yc_g == 1.0 and core.plane_mode == 15


def test_plane_clamps_pitch_to_ptch_lim_and_ignores_other_systems():
    core = plane("ardupilot.initial_mode=15", "ardupilot.ptch_lim_max_deg=5")
    ep = GcsEndpoint(target_system=1)
    half = 0.5 * math.radians(30.0)
    msg = mavlink.MAVLink_set_attitude_target_message(0, 1, 1, 0xC4, [math.cos(half), 0, math.sin(half), 0],
                                                      0, 0, 0, 0)
    exchange(core, ep, 0.0, 0.2, command=lambda t, e: e.send(t, msg))
    assert core.forced_pitch_rad == pytest.approx(math.radians(5.0)) and core.counters.commands_clamped > 0
    intruder = GcsEndpoint(sysid=42, target_system=1)
    exchange(core, intruder, 0.2, 0.4, command=lambda t, e: e.send(t, msg))
    assert core.counters.commands_rejected["wrong_source"] >= 5


def test_key_file_raw_or_passphrase(tmp_path):
    raw = bytes(range(32))
    (tmp_path / "raw.key").write_bytes(raw)
    (tmp_path / "phrase.key").write_text("correct horse battery staple\n")
    for name in ("raw.key", "phrase.key"):
        (tmp_path / name).chmod(0o600)  # ssh's rule: a key others can read is refused
    assert signing.load_key(tmp_path / "raw.key") == raw
    assert signing.load_key(tmp_path / "phrase.key") == hashlib.sha256(b"correct horse battery staple").digest()
    (tmp_path / "empty.key").write_text("")
    (tmp_path / "empty.key").chmod(0o600)
    with pytest.raises(signing.SigningKeyError):
        signing.load_key(tmp_path / "empty.key")
    assert signing.timestamp_10us(signing.EPOCH_2015_UNIX_S + 1.0) == 100_000


def test_signed_session_and_rejections_are_counted():
    core = plane("ardupilot.initial_mode=15", key=KEY)
    ep = GcsEndpoint(target_system=1, signing_key=KEY, unix_at_zero_s=UNIX0)
    ad = ArduPilotAdapter()
    ad.flying_pitch = True  # past the roll-out after engaging (tests/adapters/test_roll_out.py)
    view = VehicleView(1, 1, 246.0, 0.0, 0.0)

    def stream(t, e):
        for m in ad.command_frames(t, 1.0, view):
            e.send(t, m)

    exchange(core, ep, 0.0, 1.0, command=stream)
    good = core.counters.commands_accepted
    assert good >= 45 and ep.signing_counters.accepted_signed > 50  # telemetry is signed too
    assert ep.counters.rx_rejected_signing == 0
    # capture one genuine signed frame, then: replay it, forge one, send one unsigned
    ep.send(1.0, ad.command_frames(1.0, 1.0, view)[0])
    genuine = ep.take_frames()[0]
    assert signing.signed_timestamp(genuine) is not None
    core.receive(1.01, genuine)
    core.receive(1.02, genuine)  # replay
    forged_ep = GcsEndpoint(target_system=1, signing_key=b"\x01" * 32, unix_at_zero_s=UNIX0 + 1e6)  # far future
    forged_ep.send(1.03, ad.command_frames(1.03, 1.0, view)[0])
    for fr in forged_ep.take_frames():
        core.receive(1.03, fr)
    plain = GcsEndpoint(target_system=1)
    plain.send(1.04, ad.command_frames(1.04, 1.0, view)[0])
    for fr in plain.take_frames():
        core.receive(1.04, fr)
    sc = core.signing_counters
    assert (sc.rejected_replay, sc.rejected_bad_signature, sc.rejected_unsigned) == (1, 1, 1)
    assert core.counters.commands_accepted == good + 1
    assert core.counters.as_dict()["signing"]["rejected_replay"] == 1
    # the forged far-future timestamp did not poison the stream: genuine commands still pass
    exchange(core, ep, 1.1, 1.5, command=stream)
    assert core.counters.commands_accepted >= good + 15
    # and the station refuses telemetry signed with another key
    other = GcsEndpoint(target_system=1, signing_key=b"\x02" * 32, unix_at_zero_s=UNIX0)
    for fr in core.poll(1.6):
        other.receive(1.6, fr)
    assert other.signing_counters.rejected_bad_signature > 0 and other.counters.rx_frames == 0
