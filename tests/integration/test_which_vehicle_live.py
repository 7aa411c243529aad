"""Issue 28, item 1, live: a stranger's HEARTBEATs on the station's udpin port (sysid 9) do not
capture a station left to follow the first autopilot heard (station.target_system = 0).

- three heartbeats before the vehicle starts: the station follows the real vehicle (sysid 1), the
  first that streams telemetry, says so, engages and flies;
- a stranger that keeps beating beside the vehicle: the station flies the vehicle and says that
  another autopilot is on the link (its frames ignored).
"""

from __future__ import annotations

import os
import socket
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from tests.support.frames import FrameCapture
from tests.support.procs import finish, free_port, start_emu, start_gcs, stop, wait_bound


pytestmark = pytest.mark.slow


def stranger_heartbeats(port: int, count: int, period_s: float = 1.0) -> None:
    """``count`` HEARTBEATs of an autopilot sysid 9 to the station, one each ``period_s``."""
    cap = FrameCapture()
    mav = mavlink.MAVLink(cap, srcSystem=9, srcComponent=1)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        for _ in range(count):
            cap.buf = b""
            mav.send(mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 4))
            s.sendto(cap.buf, ("127.0.0.1", port))
            time.sleep(period_s)


def test_heartbeats_before_the_vehicle_starts_do_not_capture_the_station(tmp_path):
    port = free_port()
    gcs = start_gcs(tmp_path, port, 20.0)
    wait_bound(gcs, port)
    stranger_heartbeats(port, 3)
    gcs.emu = start_emu(tmp_path / "emu.log", port, 25.0)
    try:
        summary = finish(gcs, 60.0)
    finally:
        stop(gcs, gcs.emu)
    texts = [e["text"] for e in summary["events"]]
    assert any("vehicle sysid 9 streamed no telemetry: now following sysid 1" in t for t in texts), texts
    assert summary["engaged_at_s"] is not None and summary["ticks"] > 50, texts
    assert summary["telemetry_samples"] > 100  # from sysid 1: the stranger never sent any


def test_a_second_autopilot_on_the_link_is_said_and_the_vehicle_flown(tmp_path):
    port = free_port()
    gcs = start_gcs(tmp_path, port, 14.0)
    wait_bound(gcs, port)
    stranger = threading.Thread(target=stranger_heartbeats, args=(port, 12, 1.0), daemon=True)
    stranger.start()  # beating from before the vehicle starts until after the station stops
    time.sleep(1.5)
    gcs.emu = start_emu(tmp_path / "emu.log", port, 20.0)
    try:
        summary = finish(gcs, 60.0)
    finally:
        stop(gcs, gcs.emu)
        stranger.join(timeout=20)
    texts = [e["text"] for e in summary["events"]]
    assert any(t.startswith("another autopilot on the link: sysid") for t in texts), texts
    assert any("now following sysid 1, which does" in t for t in texts), texts
    assert summary["engaged_at_s"] is not None and summary["telemetry_samples"] > 100, texts
    assert summary["counters"]["rx_other_system"] >= 5  # the stranger's heartbeats, ignored
