"""Real processes on 127.0.0.1: the ardupilot adapter flying the emulator's ArduPlane
personality through the Case II link, the GUIDED timeout fallback, MAVProxy as a router, TCP,
and MAVLink 2 signing. Every wait is bounded; processes are stopped in ``finally``."""

from __future__ import annotations

import json
import math
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from rps_gcs.mavlink import signing
from tests.support.procs import CONFIGS, free_port, realtime, stop, wait_bound

STEP = ("--set", "reference.profile.amplitude_rad=0.15")  # 8.6 deg: pitch stays inside PTCH_LIM_MAX_DEG


# Station and vehicle in the real-time mode where permitted (busy_host.realtime): these flights
# count ticks and commands and time the GUIDED timeout; beside two CPU hogs at normal priority
# a 16 s flight through MAVProxy made 359 ticks (bound 400) and a 4 s one 46 (bound 50).
def gcs(out: Path, connect: str, duration_s: float, *args: str) -> subprocess.Popen:
    out.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "rps_gcs.cli", "--config", str(CONFIGS / "gcs.toml"), "--connect", connect,
           "--out", str(out), "--duration", str(duration_s), *realtime(), *args]
    return subprocess.Popen(cmd, stdout=(out / "gcs.out").open("w"), stderr=subprocess.STDOUT)


def emu(log: Path, to: str, duration_s: float, *args: str, link: str = "delay 250ms") -> subprocess.Popen:
    cmd = [sys.executable, "-m", "rps_vehicle_emu.emu.cli", "--json",
           "--config", str(CONFIGS / "emu.toml"), "--gcs", to,
           "--duration", str(duration_s), "--uplink", link, "--downlink", link, "--set", "stats.interval_s=0",
           *realtime(), *args]
    return subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT)


def summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def emu_exit_stats(log: Path) -> dict:
    lines = [ln for ln in log.read_text().splitlines() if ln.startswith("{") and '"exit"' in ln]
    return json.loads(lines[-1])


def test_ardupilot_adapter_flies_the_arduplane_personality_through_case2(tmp_path):
    port = free_port()
    g = gcs(tmp_path, f"udpin:127.0.0.1:{port}", 20.0, "--engage", *STEP)
    time.sleep(0.3)
    e = emu(tmp_path / "emu.log", f"udpout:127.0.0.1:{port}", 22.0, "--personality", "ardupilot")
    try:
        g.wait(timeout=40)
        e.wait(timeout=10)
    finally:
        stop(g, e)
    s = summary(tmp_path)
    assert s["adapter"] == "ardupilot"
    assert s["status"] == "settled", s
    assert s["final_abs_error_rad"] < 0.01  # measured here: ~1e-4 rad
    assert s["n_yc_peak_to_peak_last_5s_g"] < 0.2
    # every pitch command sent lies within ArduPlane's default pitch limits (-25, 20 deg)
    assert math.radians(-25.0) <= s["commanded_pitch_rad"]["min"] <= s["commanded_pitch_rad"]["max"] \
        <= math.radians(20.0)
    assert s["mode"]["confirmed"] and s["mode"]["before"] == 5 and s["mode"]["requests"] >= 1
    texts = [ev["text"] for ev in s["events"]]
    assert any("handing back custom_mode 5" in t for t in texts)
    core = emu_exit_stats(tmp_path / "emu.log")["core"]
    assert core["commands_accepted"] > 0.9 * s["ticks"] - 50
    assert core["commands_clamped"] == 0 and core["failsafe_entries"] == 0
    # the station put the vehicle back in FBWA: the tlog shows the hand-back command
    mlog = mavutil.mavlink_connection(str(tmp_path / "gcs.tlog"))
    modes = []
    for _ in range(200_000):
        m = mlog.recv_match(type=["COMMAND_LONG"])
        if m is None:
            break
        if m.command == mavutil.mavlink.MAV_CMD_DO_SET_MODE:
            modes.append(int(m.param2))
    assert modes[0] == 15 and modes[-1] == 5


def test_station_stop_lets_the_guided_timeout_fall_back(tmp_path):
    """No --engage, the vehicle already in GUIDED: the station streams, exits, and does not
    touch the mode; ~GUID_TIMEOUT later the personality falls back to level 1 g."""
    port = free_port()
    g = gcs(tmp_path, f"udpin:127.0.0.1:{port}", 4.0, *STEP)
    time.sleep(0.3)
    e = emu(tmp_path / "emu.log", f"udpout:127.0.0.1:{port}", 20.0, "--personality", "ardupilot",
            "--set", "ardupilot.initial_mode=15", link="delay 50ms")
    texts: list[tuple[float, str]] = []
    try:
        g.wait(timeout=20)
        t_stop = time.monotonic()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", port))  # the station's port: listen to what the vehicle says now
        sock.settimeout(0.3)
        mav = mavutil.mavlink.MAVLink(None)
        mav.robust_parsing = True
        deadline = t_stop + 7.0
        while time.monotonic() < deadline and not any("timeout" in t for _, t in texts):
            try:
                data = sock.recv(4096)
            except socket.timeout:
                continue
            for m in mav.parse_buffer(data) or []:
                if m.get_type() == "STATUSTEXT":
                    texts.append((time.time(), m.text))
        sock.close()
    finally:
        stop(g, e)
    s = summary(tmp_path)
    assert s["mode"]["requests"] == 0 and s["ticks"] > 50  # it flew, and never asked for a mode
    # GUID_TIMEOUT = 3 s after the last attitude target the station sent (the tlog's own time
    # stamp of it), plus the 50 ms each way; not from the station's exit, which comes after its
    # shutdown (1.5 s under load, measured: a bound of that form failed at 1.4998 s)
    mlog = mavutil.mavlink_connection(str(tmp_path / "gcs.tlog"))
    last_sent = None
    for _ in range(200_000):
        m = mlog.recv_match(type=["SET_ATTITUDE_TARGET"])
        if m is None:
            break
        last_sent = m._timestamp
    assert last_sent is not None
    hits = [(t_unix - last_sent, t) for t_unix, t in texts if "timeout" in t]
    assert hits, texts
    assert 2.9 < hits[0][0] < 4.5, hits


@pytest.mark.skipif(shutil.which("mavproxy.py") is None and not (Path(sys.executable).parent / "mavproxy.py").exists(),
                    reason="MAVProxy not installed")
def test_station_flies_the_emulator_through_mavproxy(tmp_path):
    mavproxy = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")
    p_master, p_out = free_port(), free_port()
    router = subprocess.Popen([sys.executable, mavproxy, f"--master=udpin:127.0.0.1:{p_master}",
                               f"--out=udpout:127.0.0.1:{p_out}", "--daemon", "--non-interactive",
                               "--streamrate=-1", f"--state-basedir={tmp_path}", "--default-modules=",
                               f"--logfile={tmp_path / 'mavproxy.tlog'}"],
                              cwd=tmp_path, stdout=(tmp_path / "mavproxy.out").open("w"),
                              stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    g = e = None
    try:
        # the station's 16 s count from its own start: it starts once the router listens, so the
        # router's start-up on a busy host (MAVProxy runs at normal priority) is not taken from them
        wait_bound(router, p_master, timeout_s=30.0)
        g = gcs(tmp_path, f"udpin:127.0.0.1:{p_out}", 16.0, "--set", "station.profile_duration_s=14")
        time.sleep(0.3)
        e = emu(tmp_path / "emu.log", f"udpout:127.0.0.1:{p_master}", 20.0)
        g.wait(timeout=40)
    finally:
        stop(g, e, router)
    s = summary(tmp_path)
    assert s["adapter"] == "rps" and s["ticks"] > 400
    assert s["final_abs_error_rad"] < 0.05, s  # 14 s of a 0.35 rad step: settling, through the router
    assert s["counters"]["rx_other_system"] == 0 or s["counters"]["by_type"].get("HEARTBEAT", 0) > 5
    core = emu_exit_stats(tmp_path / "emu.log")["core"]
    assert core["commands_accepted"] > 300  # the station's commands reached the vehicle via MAVProxy


def test_signed_session_over_tcp_flies(tmp_path):
    key_file = tmp_path / "key.txt"
    key_file.write_text("rps integration passphrase\n")
    key_file.chmod(0o600)  # a key others can read is refused
    port = free_port("tcp")
    e = emu(tmp_path / "emu.log", f"tcpin:127.0.0.1:{port}", 16.0, "--personality", "ardupilot",
            "--signing-key-file", str(key_file))
    time.sleep(0.8)
    g = gcs(tmp_path, f"tcp:127.0.0.1:{port}", 12.0, "--engage", "--signing-key-file", str(key_file), *STEP,
            "--set", "station.profile_duration_s=11")
    try:
        g.wait(timeout=30)
        e.wait(timeout=10)
    finally:
        stop(g, e)
    s = summary(tmp_path)
    assert s["signing"]["enabled"] and s["signing"]["accepted_signed"] > 400
    assert s["counters"]["rx_rejected_signing"] == 0
    assert s["ticks"] > 400 and s["final_abs_error_rad"] < 0.02, s
    core = emu_exit_stats(tmp_path / "emu.log")["core"]
    assert core["signing"]["accepted_signed"] > 400 and core["commands_accepted"] > 400
    assert core["signing"]["rejected_unsigned"] == core["signing"]["rejected_bad_signature"] == 0


def test_forged_unsigned_and_replayed_commands_are_rejected_and_counted(tmp_path):
    key_file = tmp_path / "key.txt"
    key_file.write_text("the vehicle's key\n")
    key_file.chmod(0o600)
    key = signing.load_key(key_file)
    port = free_port()
    # 30 s: a bound (it is stopped once the frames are in); a fixed 4 s ran out on a busy host
    # while the wrong-key station below started (0 commands seen)
    e = emu(tmp_path / "emu.log", f"udpin:127.0.0.1:{port}", 30.0, "--personality", "ardupilot",
            "--set", "ardupilot.initial_mode=15", "--signing-key-file", str(key_file), link="delay 10ms")
    # and a station with the wrong key listening to it
    p2 = free_port()
    wrong = tmp_path / "wrong.txt"
    wrong.write_text("not the key\n")
    wrong.chmod(0o600)
    # The wrong-key station listens first and is stopped (SIGINT: its summary is written) once the
    # vehicle has sent its 4 s: on a busy host the two start-ups took seconds and a station with a
    # fixed 3 s beside a vehicle with 4 s heard none of it (0 bad signatures). 30 s: a bound only.
    g = gcs(tmp_path / "gcs", f"udpin:127.0.0.1:{p2}", 30.0, "--signing-key-file", str(wrong))
    e2 = None
    try:
        wait_bound(g, p2, timeout_s=30.0)
        e2 = emu(tmp_path / "emu2.log", f"udpout:127.0.0.1:{p2}", 4.0, "--personality", "ardupilot",
                 "--signing-key-file", str(key_file), link="delay 10ms")
        wait_bound(e, port)  # a condition, not a fixed sleep: the frames below must not be lost
        from rps_gcs.adapters import VehicleView
        from rps_gcs.adapters.ardupilot import ArduPilotAdapter
        from rps_gcs.mavlink.endpoint import GcsEndpoint

        ad = ArduPilotAdapter()
        ad.flying_pitch = True  # past the roll-out: every frame below carries pitch (tests/adapters/test_roll_out.py)
        view = VehicleView(1, 1, 246.0, 0.0, 0.0)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        good = GcsEndpoint(target_system=1, signing_key=key, unix_at_zero_s=time.time())
        forged = GcsEndpoint(target_system=1, signing_key=b"\x07" * 32, unix_at_zero_s=time.time())
        plain = GcsEndpoint(target_system=1)
        captured = []
        for k in range(5):
            for ep in (good, forged, plain):
                for m in ad.command_frames(0.02 * k, 1.0, view):
                    ep.send(0.02 * k, m)
            frames = good.take_frames()
            captured += frames
            for fr in frames + forged.take_frames() + plain.take_frames():
                sock.sendto(fr, ("127.0.0.1", port))
            time.sleep(0.02)
        for fr in captured:  # replay everything the genuine station sent
            sock.sendto(fr, ("127.0.0.1", port))
        sock.close()
        time.sleep(1.0)  # through its 10 ms link; then stopped (SIGINT: its exit stats are written)
        stop(e)
        e2.wait(timeout=30)
    finally:
        stop(e, e2, g)
    core = emu_exit_stats(tmp_path / "emu.log")["core"]
    sc = core["signing"]
    assert core["commands_accepted"] == 5  # only the genuine SET_ATTITUDE_TARGETs
    assert sc["rejected_bad_signature"] == 10 and sc["rejected_unsigned"] == 10 and sc["rejected_replay"] == 10
    assert core["commands_rejected"]["signing_replay"] == 10
    s = summary(tmp_path / "gcs")
    assert s["signing"]["rejected_bad_signature"] > 20 and s["ticks"] == 0  # wrong key: nothing accepted
