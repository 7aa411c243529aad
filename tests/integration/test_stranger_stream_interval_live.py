"""Issue 28, item 2, live: on an unsigned link a stranger's MAV_CMD_SET_MESSAGE_INTERVAL slows the
vehicle's telemetry to one sample in 10 s (the emulator obeys any sender, as ArduPilot and PX4
do). The station asks for its streams again within a few telemetry periods and flies on; before,
it sat 1.2 s in failsafe until its 1 Hz housekeeping noticed.

Station udpin, vehicle udpout (its ephemeral port found with psutil), both in the real-time mode
where permitted; the stranger (sysid 77) sends once, 8 s into the flight. Bounded in time."""

from __future__ import annotations

import os
import socket
import time

import psutil
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from tests.support.busy_host import realtime
from tests.support.frames import FrameCapture
from tests.support.procs import finish, free_port, start_emu, start_gcs, wait_bound


pytestmark = pytest.mark.slow

# every stream the rps adapter asks for, and the ones it may pair from
SLOWED = (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mavlink.MAVLINK_MSG_ID_HIGHRES_IMU,
          mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_VFR_HUD, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
          mavlink.MAVLINK_MSG_ID_SCALED_IMU, mavlink.MAVLINK_MSG_ID_RAW_IMU)


def _vehicle_port(pid: int, timeout_s: float = 20.0) -> int:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for c in psutil.Process(pid).net_connections(kind="udp"):
            if c.laddr and c.laddr.ip == "127.0.0.1":
                return c.laddr.port
        time.sleep(0.05)
    raise TimeoutError(f"pid {pid} bound no UDP socket in {timeout_s} s")


def _slow_every_stream(port: int) -> None:
    cap = FrameCapture()
    mav = mavlink.MAVLink(cap, srcSystem=77, srcComponent=190)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        for msg_id in SLOWED:
            cap.buf = b""
            mav.send(mav.command_long_encode(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, 10e6,
                                             0, 0, 0, 0, 0))
            s.sendto(cap.buf, ("127.0.0.1", port))


def test_a_stranger_who_slows_the_telemetry_costs_the_station_a_round_trip_not_a_second(tmp_path):
    port = free_port()
    gcs = start_gcs(tmp_path, port, 16.0, extra=realtime())
    wait_bound(gcs, port)
    gcs.emu = start_emu(tmp_path / "emu.log", port, 60.0, extra=realtime())
    try:
        vport = _vehicle_port(gcs.emu.pid)
        time.sleep(8.0)
        _slow_every_stream(vport)
    finally:
        summary = finish(gcs, 60.0)
    texts = [e["text"] for e in summary["events"]]
    assert summary["stream_rerequests"] >= 1, texts
    assert any("asked the vehicle for its streams again" in t for t in texts), texts
    # the silence a stranger buys: his command's way up, the station's 0.1 s to notice, its request
    # up and the samples down (≈ 0.6 s at this 0.25 / 0.25 s link) against the 0.5 s failsafe
    # timeout: ≈ 0.1 s in failsafe (0.84 s here before, 1.2 s in the issue; room left for a busy host)
    lost = summary["health"]["time_in_status_s"].get("telemetry lost", 0.0)
    assert lost < 0.6, (lost, texts)
    assert summary["engaged_at_s"] is not None, texts
    # (whether the flight settles is the clean flights' business: on a busy host this one
    # engaged 4.6 s late and its 16 s ended in a limit cycle with 0.1 s of telemetry lost)
