"""rps-emu as a real process on 127.0.0.1, spoken to in real MAVLink bytes (and by real peers)."""

from __future__ import annotations

import asyncio
import random
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mv

from rps_gcs.mavlink.carrier import TYPE_MASK_PITCH_RATE_ONLY
from rps_vehicle_emu.emu.modes import Mode
from tests.support.busy_host import arrival_s, realtime, stamp_arrivals
from tests.support.ports import free_port

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "emu.toml"
VENV_BIN = Path(sys.executable).parent


def start_emu(gcs: str, *args: str) -> subprocess.Popen:
    """In the real-time mode where permitted (busy_host.realtime): these tests count its messages'
    rates and time its replies; beside two CPU hogs at normal priority it ran 4 139 of 10 000 plant
    ticks in 20 s and sent ATTITUDE at 44 Hz instead of 50."""
    cmd = [sys.executable, "-m", "rps_vehicle_emu.emu.cli", "--json", "--config", str(CONFIG), "--gcs", gcs,
           "--set", "stats.interval_s=0", *realtime(), *args]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def stop(proc: subprocess.Popen) -> str:
    """SIGTERM (the clean path), then SIGKILL if it hangs; returns its stderr."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate(timeout=5)
    return err or ""


class UdpGcs:
    """A minimal ground station: a UDP socket on an ephemeral port and a pymavlink parser."""

    def __init__(self, sysid: int = 255, compid: int = 190):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.01)
        stamp_arrivals(self.sock)  # replies timed at their arrival, not at this reader's wake-up
        self.port = self.sock.getsockname()[1]
        self.hit_t: float | None = None  # the arrival (monotonic s) of what wait_for returned
        self.mav = mv.MAVLink(None, sysid, compid)
        self.rx = mv.MAVLink(None, 0, 0)
        self.rx.robust_parsing = True
        self.peer = None

    def close(self):
        self.sock.close()

    def send(self, msg) -> None:
        assert self.peer is not None, "no datagram from the emulator yet"
        self.sock.sendto(self.frame(msg), self.peer)

    def frame(self, msg) -> bytes:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf

    def read(self, duration_s: float, until=None) -> list[tuple[float, object]]:
        """Collect (receive time, message) for ``duration_s`` or until ``until(msg)``; bounded."""
        out, t_end = [], time.monotonic() + duration_s
        for _ in range(1_000_000):
            if time.monotonic() >= t_end:
                break
            try:
                data, anc, _, addr = self.sock.recvmsg(65536, 64)
            except socket.timeout:
                continue
            self.peer = addr
            t = arrival_s(anc)
            for m in self.rx.parse_buffer(data) or []:
                out.append((t, m))
                if until is not None and until(m):
                    return out
        return out

    def wait_for(self, name: str, timeout_s: float, pred=lambda m: True):
        msgs = self.read(timeout_s, until=lambda m: m.get_type() == name and pred(m))
        hits = [(t, m) for t, m in msgs if m.get_type() == name and pred(m)]
        assert hits, f"no {name} within {timeout_s} s"
        self.hit_t = hits[-1][0]
        return hits[-1][1]


def stamped_rate_hz(msgs, name: str) -> float:
    """The rate of ``name`` by its own time_boot_ms stamps: (n - 1) / span. Not a count over the
    reader's window: a reader descheduled at the window's end (a loaded machine) reads what
    arrived meanwhile after the window, and the count falls short."""
    t_ms = [m.time_boot_ms for _, m in msgs if m.get_type() == name]
    assert len(t_ms) >= 20, f"{len(t_ms)} {name} in the window"
    return (len(t_ms) - 1) / ((t_ms[-1] - t_ms[0]) / 1000.0)


@pytest.fixture(scope="module")
def delayed_emu():
    """Emulator with 100 ms up / 150 ms down, and its ground station."""
    gcs = UdpGcs()
    proc = start_emu(f"udpout:127.0.0.1:{gcs.port}", "--uplink", "delay 100ms", "--downlink", "delay 150ms")
    try:
        gcs.wait_for("HEARTBEAT", 15.0)
        yield proc, gcs
    finally:
        stop(proc)
        gcs.close()


def test_heartbeat_and_attitude_arrive(delayed_emu):
    proc, gcs = delayed_emu
    hb = gcs.wait_for("HEARTBEAT", 3.0)
    assert hb.type == mv.MAV_TYPE_FIXED_WING and hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    att = gcs.wait_for("ATTITUDE", 1.0)
    assert 0.0 < att.pitch < 0.1 and att.roll == 0.0


def test_set_message_interval_changes_measured_rate(delayed_emu):
    _, gcs = delayed_emu
    gcs.read(0.2)
    before = stamped_rate_hz(gcs.read(1.0), "ATTITUDE")
    gcs.send(gcs.mav.command_long_encode(1, 1, mv.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                         mv.MAVLINK_MSG_ID_ATTITUDE, 5000, 0, 0, 0, 0, 0))
    ack = gcs.wait_for("COMMAND_ACK", 2.0, lambda m: m.command == mv.MAV_CMD_SET_MESSAGE_INTERVAL)
    assert ack.result == mv.MAV_RESULT_ACCEPTED
    gcs.read(0.1)
    after = stamped_rate_hz(gcs.read(1.0), "ATTITUDE")
    gcs.send(gcs.mav.command_long_encode(1, 1, mv.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                         mv.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0))
    gcs.wait_for("COMMAND_ACK", 2.0)
    print(f"\n[emu] measured ATTITUDE rate: default {before:.1f} Hz, after 5000 us interval {after:.1f} Hz")
    assert 47.5 <= before <= 52.5
    assert 190 <= after <= 210


def test_timesync_round_trip_is_uplink_plus_downlink_delay(delayed_emu):
    _, gcs = delayed_emu
    rtts_ms = []
    for _ in range(8):
        ts1 = time.monotonic_ns()
        gcs.send(gcs.mav.timesync_encode(0, ts1))
        reply = gcs.wait_for("TIMESYNC", 2.0, lambda m: m.ts1 == ts1)
        rtts_ms.append((gcs.hit_t * 1e9 - reply.ts1) / 1e6)  # to the reply's arrival, not its read
    print(f"\n[emu] TIMESYNC RTT through 100 ms + 150 ms: median {statistics.median(rtts_ms):.1f} ms, "
          f"range {min(rtts_ms):.1f}..{max(rtts_ms):.1f} ms")
    assert all(230.0 <= r <= 270.0 for r in rtts_ms)


def test_garbage_datagrams_leave_it_running_and_answering(delayed_emu):
    proc, gcs = delayed_emu
    gcs.read(0.1)
    rnd = random.Random(1)
    for i in range(1500):
        junk = bytes(rnd.getrandbits(8) for _ in range(rnd.randint(0, 280)))
        if i % 3 == 0 and junk:  # some that look like MAVLink2 starts
            junk = b"\xfd" + junk
        gcs.sock.sendto(junk, gcs.peer)
        if i % 100 == 99:  # pace it: netem's default queue limit (1000 packets) would drop a burst
            gcs.read(0.03)
    ts1 = time.monotonic_ns()
    gcs.send(gcs.mav.timesync_encode(0, ts1))
    assert gcs.wait_for("TIMESYNC", 3.0, lambda m: m.ts1 == ts1)
    assert proc.poll() is None
    assert gcs.wait_for("HEARTBEAT", 2.0)


def test_streamed_pitch_rate_moves_the_vehicle_then_failsafe():
    gcs = UdpGcs()
    proc = start_emu(f"udpout:127.0.0.1:{gcs.port}", "--uplink", "delay 10ms", "--downlink", "delay 10ms",
                     "--set", "failsafe.timeout_s=0.5", "--set", "rates.scaled_imu_hz=50")
    try:
        gcs.wait_for("HEARTBEAT", 15.0)
        level = gcs.wait_for("SCALED_IMU", 2.0)
        q_cmd = 0.04  # rad/s: n_yc = 1 + q V / g ~ 2 g
        msgs = []
        for _ in range(75):  # 1.5 s at 50 Hz
            gcs.send(gcs.mav.set_attitude_target_encode(0, 1, 1, TYPE_MASK_PITCH_RATE_ONLY, [1, 0, 0, 0],
                                                        0.0, q_cmd, 0.0, 0.0))
            msgs += gcs.read(0.02)
        att = [m for _, m in msgs if m.get_type() == "ATTITUDE"][-10:]
        imu = [m for _, m in msgs if m.get_type() == "SCALED_IMU"][-10:]
        hb = [m for _, m in msgs if m.get_type() == "HEARTBEAT"]
        print(f"\n[emu] q_cmd {q_cmd} rad/s -> pitchspeed {att[-1].pitchspeed:.4f} rad/s, "
              f"zacc {imu[-1].zacc} mG (level {level.zacc} mG)")
        # The emulator flies Case II uncertainties (configs/emu.toml), so q does not settle exactly
        # on q_cmd (that is the station's job); the CAS does pull to the ~2 g the rate stands for.
        assert statistics.mean(m.pitchspeed for m in att) > 0.25 * q_cmd
        assert statistics.mean(m.zacc for m in imu) < -1600  # ~2 g of specific force
        assert any(m.custom_mode == Mode.REMOTE for m in hb)
        # stop commanding: the failsafe must announce itself and switch mode
        text = gcs.wait_for("STATUSTEXT", 3.0, lambda m: m.text.startswith("failsafe"))
        assert text.text == "failsafe: no command for 0.5 s, holding 1 g"
        assert gcs.wait_for("HEARTBEAT", 2.0).custom_mode == Mode.FAILSAFE
    finally:
        err = stop(proc)
        gcs.close()
    assert '"event": "exit"' in err and '"failsafe_entries": 1' in err  # stats flushed on SIGTERM


def test_config_error_names_file_key_reason_and_exits_2(tmp_path):
    """A bad value names where it came from: the --set that gave it, or the file."""
    def emu(config, *sets):
        return subprocess.run([sys.executable, "-m", "rps_vehicle_emu.emu.cli", "--json", "--config", str(config),
                               *sets, "--duration", "1"], capture_output=True, text=True, timeout=30)

    r = emu(CONFIG, "--set", "failsafe.timeout_s=-1")
    assert r.returncode == 2
    assert "--set failsafe.timeout_s=-1: failsafe.timeout_s: must lie in" in r.stderr
    bad = tmp_path / "bad_emu.toml"
    text = CONFIG.read_text()
    assert "[failsafe]\ntimeout_s = 1.0" in text
    bad.write_text(text.replace("[failsafe]\ntimeout_s = 1.0", "[failsafe]\ntimeout_s = -1"))
    r = emu(bad)
    assert r.returncode == 2
    assert f"{bad}: failsafe.timeout_s: must lie in" in r.stderr, r.stderr


@pytest.mark.skipif(not (VENV_BIN / "mavproxy.py").exists() and not shutil.which("mavproxy.py"),
                    reason="MAVProxy not installed")
def test_mavproxy_connects_and_forwards_our_telemetry(tmp_path):
    master_port = free_port()
    out = UdpGcs()
    mavproxy = str(VENV_BIN / "mavproxy.py") if (VENV_BIN / "mavproxy.py").exists() else "mavproxy.py"
    mp = subprocess.Popen([sys.executable, mavproxy, f"--master=udpin:127.0.0.1:{master_port}",
                           f"--out=udpout:127.0.0.1:{out.port}", "--daemon", "--non-interactive",
                           f"--state-basedir={tmp_path}", "--default-modules=", "--streamrate=-1"],
                          stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          cwd=tmp_path, text=True)
    emu = start_emu(f"udpout:127.0.0.1:{master_port}", "--uplink", "delay 0ms", "--downlink", "delay 0ms")
    try:
        hb = out.wait_for("HEARTBEAT", 20.0, lambda m: m.get_srcSystem() == 1)
        assert hb.type == mv.MAV_TYPE_FIXED_WING
        assert out.wait_for("ATTITUDE", 3.0, lambda m: m.get_srcSystem() == 1)
    finally:
        stop(emu)
        mp.send_signal(signal.SIGINT)
        try:
            mp.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            mp.kill()
            mp.communicate(timeout=5)
        out.close()


def test_mavsdk_connects_as_ground_station_and_reads_attitude():
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.asyncio import Configuration, Mavsdk
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    port = free_port()

    async def session():
        config = Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
        async with Mavsdk(config) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            emu = start_emu(f"udpout:127.0.0.1:{port}", "--uplink", "delay 0ms", "--downlink", "delay 0ms")
            try:
                system = await sdk.first_autopilot(timeout_s=15.0)
                assert system is not None, "MAVSDK saw no autopilot"
                assert await system.has_autopilot()
                telemetry = TelemetryAsync(system)
                gen = telemetry.subscribe_attitude_euler()
                angles = await asyncio.wait_for(gen.__anext__(), timeout=5.0)
                await gen.aclose()
                return angles, emu
            except BaseException:
                stop(emu)
                raise

    angles, emu = asyncio.run(asyncio.wait_for(session(), timeout=30.0))
    stop(emu)
    print(f"\n[emu] MAVSDK attitude: pitch {angles.pitch_deg:.3f} deg, roll {angles.roll_deg:.3f} deg")
    assert 0.0 < angles.pitch_deg < 5.0 and abs(angles.roll_deg) < 0.01


def test_tcpin_and_udpin_connection_strings_answer():
    """tcpin: listen, frame the TCP byte stream; udpin: bind, reply to the last sender."""
    tcp_port, udp_port = free_port("tcp"), free_port()
    procs = [start_emu(f"tcpin:127.0.0.1:{tcp_port}", "--uplink", "delay 0ms", "--downlink", "delay 0ms"),
             start_emu(f"udpin:127.0.0.1:{udp_port}", "--uplink", "delay 0ms", "--downlink", "delay 0ms")]
    gcs = UdpGcs()
    try:
        conn = None
        for _ in range(150):  # the process needs ~1 s to start listening
            try:
                conn = socket.create_connection(("127.0.0.1", tcp_port), timeout=0.1)
                break
            except OSError:
                time.sleep(0.1)
        assert conn is not None, "tcpin never listened"
        ts1 = 424242
        frame = gcs.frame(gcs.mav.timesync_encode(0, ts1))
        conn.sendall(frame[:5])  # a frame split across TCP segments must still parse
        time.sleep(0.05)
        conn.sendall(frame[5:])
        conn.settimeout(0.1)
        rx, got = mv.MAVLink(None, 0, 0), None
        rx.robust_parsing = True
        t_end = time.monotonic() + 5.0
        while got is None and time.monotonic() < t_end:
            try:
                data = conn.recv(65536)
            except socket.timeout:
                continue
            got = next((m for m in rx.parse_buffer(data) or [] if m.get_type() == "TIMESYNC"), None)
        conn.close()
        assert got is not None and got.ts1 == ts1

        gcs.peer = ("127.0.0.1", udp_port)  # udpin: we speak first, it replies to us
        got = None
        for _ in range(50):
            gcs.send(gcs.mav.timesync_encode(0, ts1))
            msgs = gcs.read(0.1, until=lambda m: m.get_type() == "TIMESYNC")
            got = next((m for _, m in msgs if m.get_type() == "TIMESYNC"), None)
            if got is not None:
                break
        assert got is not None and got.ts1 == ts1
    finally:
        for p in procs:
            stop(p)
        gcs.close()
