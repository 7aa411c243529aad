"""The ground station flying the emulator through the Case II link, real processes, loopback."""

from __future__ import annotations

import json
import os
import signal
import socket
import time

import numpy as np
import pytest

from rps_gcs.display.rerun_display import DEG, read_series
from rps_vehicle_emu.emu.modes import Mode
from tests.support.procs import free_port, realtime, start_emu, start_gcs, stop, wait_for_line

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

FAILSAFE_MODE = Mode.FAILSAFE  # the emulator's HEARTBEAT.custom_mode in its failsafe (docs/protocol.md)

# Alone (make test's second part): these flights measure the link they fly through (TIMESYNC, the
# samples' ages) and time a restart. Beside the first files, the fast engine's background compile
# and a second worker, two fresh clones' runs of 2026-12-15 each failed one of them: the measured
# downlink 0.62 and 0.89 s against 0.25 s (RTT still 0.5 s), and a restarted emulator not heard
# before the station's 16 s ended.
pytestmark = pytest.mark.exclusive


@pytest.mark.parametrize("flight", ["clean", "lossy"])
def test_case2_spasm_history_settles_on_the_reference(case2_flights, flight):
    out, s = case2_flights[flight]
    assert s["status"] == "settled", s
    assert s["final_abs_error_rad"] < 0.02
    assert s["n_yc_max_abs_g"] < 8.0
    assert s["n_yc_peak_to_peak_last_5s_g"] < 0.5
    assert s["internal_errors"] == 0
    # the station measured the link it flew through (0.25 s each way)
    assert s["measured_rtt_s"] == pytest.approx(0.5, abs=0.06)
    assert s["measured_uplink_s"] + s["measured_downlink_s"] == pytest.approx(0.5, abs=0.08)


def test_lossy_link_is_seen_as_loss_not_as_a_crash(case2_flights):
    _, clean = case2_flights["clean"]
    _, lossy = case2_flights["lossy"]
    assert lossy["telemetry_samples"] < 0.97 * clean["telemetry_samples"]  # 5 % of each message lost
    assert lossy["counters"]["rx_bad"] == 0  # loss and reordering are not corruption


def test_recording_tlog_and_summary_agree(case2_flights):
    out, s = case2_flights["clean"]
    t_ref, ref = read_series(out / "run.rrd", "/fpa/ref")
    _, pred = read_series(out / "run.rrd", "/fpa/predicted")
    t_del, delayed = read_series(out / "run.rrd", "/fpa/delayed")
    _, lam = read_series(out / "run.rrd", "/ctrl/lambda_hat")
    _, age = read_series(out / "run.rrd", "/link/telemetry_age_s")
    assert len(ref) == s["ticks"] and len(delayed) == s["telemetry_samples"]
    assert ref[-1] == pytest.approx(0.35 * DEG, abs=0.05)
    assert abs(delayed[-1] - ref[-1]) / DEG < 0.03
    assert lam[-1] == pytest.approx(s["lambda_hat_final"], abs=1e-9)
    assert np.median(age) == pytest.approx(0.26, abs=0.03)  # downlink + half a telemetry period
    # a standard tlog: pymavlink reads back both sides of the conversation
    mlog = mavutil.mavlink_connection(str(out / "gcs.tlog"))
    seen = {}
    for _ in range(200_000):
        m = mlog.recv_match()
        if m is None:
            break
        seen[m.get_type()] = seen.get(m.get_type(), 0) + 1
    assert seen.get("SET_ATTITUDE_TARGET", 0) >= s["ticks"] - 5
    assert seen.get("HIGHRES_IMU", 0) == s["counters"]["by_type"]["HIGHRES_IMU"]
    assert seen.get("HEARTBEAT", 0) > 20
    events = [e["text"] for e in s["events"]]
    assert any(e.startswith("engaged") for e in events)


def test_emulator_restart_is_flagged_and_flight_resumes(tmp_path):
    port = free_port()
    # Paced by what the station says, not by fixed sleeps from the Popen: on a busy host the
    # processes' start-up took longer than the 6 s this once waited before the kill (the station
    # had never heard the first vehicle, so no failsafe). Real-time where permitted (realtime()).
    # The station's 60 s are an upper bound; it is stopped (SIGINT: summary written) 6 s after
    # it flagged the restart, the time the new vehicle needs to climb back.
    gcs = start_gcs(tmp_path, port, 60.0, extra=realtime())
    time.sleep(0.3)
    emu = start_emu(tmp_path / "emu1.log", port, 60, extra=realtime())
    try:
        assert wait_for_line(tmp_path / "gcs.out", "remote n_yc control active", 30.0)
        time.sleep(3.0)
        emu.send_signal(signal.SIGKILL)
        emu.wait(timeout=5)
        time.sleep(1.5)  # silent link: the ground-side failsafe engages
        emu = start_emu(tmp_path / "emu2.log", port, 60, extra=realtime())
        assert wait_for_line(tmp_path / "gcs.out", "vehicle restarted", 30.0)
        time.sleep(6.0)
    finally:
        stop(gcs, emu)
    s = json.loads((tmp_path / "summary.json").read_text())
    texts = [e["text"] for e in s["events"]]
    i_fs = next(i for i, t in enumerate(texts) if t.startswith("failsafe"))
    i_restart = next(i for i, t in enumerate(texts) if "vehicle restarted" in t)
    i_back = next(i for i, t in enumerate(texts) if t.startswith("telemetry regained") and i > i_fs)
    assert i_fs < i_back and i_restart <= i_back + 1
    # after the restart it flies again: the reference step is tracked by the new vehicle
    _, delayed = read_series(tmp_path / "run.rrd", "/fpa/delayed")
    assert delayed[-1] > 10.0  # degrees: climbing toward 0.35 rad = 20 deg again


def test_station_killed_engages_vehicle_failsafe(tmp_path):
    port = free_port()
    gcs = start_gcs(tmp_path, port, 30.0)
    time.sleep(0.3)
    emu = start_emu(tmp_path / "emu.log", port, 30, "delay 50ms", "delay 50ms")
    try:
        # the vehicle flies the station's commands (a loaded machine takes seconds to get there)
        assert wait_for_line(tmp_path / "gcs.out", "remote n_yc control active", 20.0)
        time.sleep(2.5)
        gcs.send_signal(signal.SIGKILL)
        gcs.wait(timeout=5)
        # take the station's port and listen to what the vehicle says now
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", port))
        sock.settimeout(0.5)
        mav = mavutil.mavlink.MAVLink(None)
        mav.robust_parsing = True
        texts, modes = [], []
        deadline = time.monotonic() + 6.0
        # the one-shot STATUSTEXT may go out before the port is ours again; the 1 Hz heartbeat's
        # custom_mode (docs/protocol.md: FAILSAFE) repeats
        while time.monotonic() < deadline and not (any("failsafe" in t for t in texts) or FAILSAFE_MODE in modes):
            try:
                data = sock.recv(4096)
            except socket.timeout:
                continue
            for m in mav.parse_buffer(data) or []:
                if m.get_type() == "STATUSTEXT":
                    texts.append(m.text)
                elif m.get_type() == "HEARTBEAT":
                    modes.append(m.custom_mode)
        sock.close()
    finally:
        stop(emu, gcs)
    assert any("failsafe" in t for t in texts) or FAILSAFE_MODE in modes, (texts, modes)
    # the recording and tlog the killed station left behind are still readable
    t, ref = read_series(tmp_path / "run.rrd", "/fpa/ref")
    assert len(ref) > 50
    mlog = mavutil.mavlink_connection(str(tmp_path / "gcs.tlog"))
    assert mlog.recv_match(type="HEARTBEAT") is not None
