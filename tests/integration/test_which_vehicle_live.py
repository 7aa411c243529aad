"""Issue 28, item 1, live: a stranger's HEARTBEATs on the station's udpin port (sysid 9) do not
capture a station left to follow the first autopilot heard (station.target_system = 0).

- three heartbeats before the vehicle starts, then silence: the station follows the real vehicle
  (sysid 1), says so, engages and flies;
- a stranger that keeps beating beside the vehicle: the station says there are two autopilots and
  does not engage (the operator sets station.target_system, or signs the link).
"""

from __future__ import annotations

import os
import socket
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from procs import finish, free_udp_port, start_emu, start_gcs, stop, wait_udp_bound  # noqa: E402

pytestmark = pytest.mark.slow


class _Cap:
    def __init__(self):
        self.buf = b""

    def write(self, b):
        self.buf += bytes(b)


def stranger_heartbeats(port: int, count: int, period_s: float = 1.0) -> None:
    """``count`` HEARTBEATs of an autopilot sysid 9 to the station, one each ``period_s``."""
    cap = _Cap()
    mav = mavlink.MAVLink(cap, srcSystem=9, srcComponent=1)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        for _ in range(count):
            cap.buf = b""
            mav.send(mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 4))
            s.sendto(cap.buf, ("127.0.0.1", port))
            time.sleep(period_s)


def test_heartbeats_before_the_vehicle_starts_do_not_capture_the_station(tmp_path):
    port = free_udp_port()
    gcs = start_gcs(tmp_path, port, 20.0)
    wait_udp_bound(gcs, port)
    stranger_heartbeats(port, 3)
    gcs.emu = start_emu(tmp_path / "emu.log", port, 25.0)
    try:
        summary = finish(gcs, 60.0)
    finally:
        stop(gcs, gcs.emu)
    texts = [e["text"] for e in summary["events"]]
    assert any("vehicle sysid 9 fell silent before it streamed telemetry: now following sysid 1" in t
               for t in texts), texts
    assert summary["engaged_at_s"] is not None and summary["ticks"] > 50, texts
    assert summary["telemetry_samples"] > 100  # from sysid 1: the stranger never sent any


def test_a_second_autopilot_on_the_link_blocks_engagement_and_is_said(tmp_path):
    port = free_udp_port()
    gcs = start_gcs(tmp_path, port, 12.0)
    wait_udp_bound(gcs, port)
    gcs.emu = start_emu(tmp_path / "emu.log", port, 20.0)
    try:
        stranger_heartbeats(port, 10, period_s=1.0)  # beating beside the vehicle for 10 s
        summary = finish(gcs, 60.0)
    finally:
        stop(gcs, gcs.emu)
    texts = [e["text"] for e in summary["events"]]
    said = [t for t in texts if t.startswith("another autopilot on the link: sysid")]
    assert said, texts
    if summary["engaged_at_s"] is None:  # the stranger was heard before the station could engage
        assert "does not engage" in said[0]
        assert "waiting for one autopilot on the link" in (tmp_path / "gcs.out").read_text()
    else:  # engaged before the first stranger beat: kept flying its vehicle, and said so
        assert "keeps flying its vehicle" in said[0]
