"""Issue 26, live: the real rps-gcs on 127.0.0.1 knows how old what it flies is.

- a vehicle whose samples are stamped 2 s, 30 s or 300 s ago (its TIMESYNC answers are honest):
  nothing is ever commanded;
- a station descheduled mid-flight (SIGSTOP for 2 s, what a busy machine does to it) says
  ``station overloaded``, drops the backlog, and no tick flies a sample older than the bound;
- a relay forging TIMESYNC replies by +3 s / -3 s mid-flight: ``link suspect`` within 2 s, the
  forged offsets refused, the flight goes on.
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from tests.support.frames import FrameCapture
from tests.support.procs import finish, free_port, start_emu, start_gcs, stop, wait_bound, wait_for_line


pytestmark = pytest.mark.slow


class OldVehicle:
    """A vehicle on 127.0.0.1 that answers TIMESYNC with its true clock but stamps every sample
    ``age_s`` in the past: the station's clock offset is right, so it can tell the samples are old."""

    def __init__(self, gcs_port: int, age_s: float):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.gcs = ("127.0.0.1", gcs_port)
        self.cap = FrameCapture()
        self.mav = mavlink.MAVLink(self.cap, srcSystem=1, srcComponent=1)
        self.rx = mavlink.MAVLink(None)
        self.rx.robust_parsing = True
        self.t_boot = time.monotonic() - 1000.0  # booted long ago: 300 s old stamps stay positive
        self.age_s = age_s
        self.received: dict[str, int] = {}

    def clock_s(self) -> float:
        return time.monotonic() - self.t_boot

    def send(self, msg) -> None:
        self.cap.buf = b""
        self.mav.send(msg)
        self.sock.sendto(self.cap.buf, self.gcs)

    def run(self, duration_s: float, rate_hz: float = 50.0) -> None:
        t_end = time.monotonic() + duration_s
        next_hb = next_sample = time.monotonic()
        for _ in range(int(duration_s * rate_hz * 4) + 100):  # bounded in count and in time
            now = time.monotonic()
            if now >= t_end:
                return
            if now >= next_hb:
                self.send(self.mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC,
                                                    0, 0, mavlink.MAV_STATE_ACTIVE))
                next_hb = now + 1.0
            if now >= next_sample:
                stamp = self.clock_s() - self.age_s
                ms = int(stamp * 1e3)
                self.send(self.mav.local_position_ned_encode(ms, 0, 0, -1000, 240.0, 0, 0))
                self.send(self.mav.highres_imu_encode(ms * 1000, 0, 0, -9.80665, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
                next_sample = now + 1.0 / rate_hz
            ready, _, _ = select.select([self.sock], [], [], max(0.0, min(next_sample, next_hb) - time.monotonic()))
            if ready:
                self._answer(self.sock.recv(65535))

    def _answer(self, data: bytes) -> None:
        for m in self.rx.parse_buffer(data) or []:
            kind = m.get_type()
            self.received[kind] = self.received.get(kind, 0) + 1
            if kind == "TIMESYNC" and m.tc1 == 0:
                self.send(self.mav.timesync_encode(int(self.clock_s() * 1e9), m.ts1))


@pytest.mark.parametrize("age_s", [2.0, 30.0, 300.0])
def test_samples_stamped_long_ago_are_never_flown(tmp_path, age_s):
    port = free_port()
    gcs = start_gcs(tmp_path, port, 8.0)
    wait_bound(gcs, port)
    vehicle = OldVehicle(port, age_s)
    try:
        vehicle.run(6.0)
        summary = finish_alone(gcs, 30.0)
    finally:
        stop(gcs)
        vehicle.sock.close()
    out = (tmp_path / "gcs.out").read_text()
    assert vehicle.received.get("TIMESYNC", 0) >= 3, out  # the station asked, the vehicle answered
    assert vehicle.received.get("NAMED_VALUE_FLOAT", 0) == 0, out  # no n_yc command, ever
    assert summary["engaged_at_s"] is None and summary["ticks"] == 0
    assert summary["samples_over_age"] >= 100 and summary["clock_offset_s"] is not None
    # the console says why it waits: the samples' age, or the link that age makes inconsistent
    # (samples 2 s old over a round trip of a few ms cannot be an honest downlink)
    waiting = [line for line in out.splitlines() if line.startswith("status:") and "waiting for" in line]
    assert any("waiting for fresh telemetry" in line or "waiting for a consistent link" in line
               for line in waiting), waiting


def finish_alone(gcs, timeout_s: float) -> dict:
    gcs.wait(timeout=timeout_s)
    return json.loads((Path(gcs.args[gcs.args.index("--out") + 1]) / "summary.json").read_text())


def test_a_station_descheduled_mid_flight_flies_no_stale_sample(tmp_path):
    from rps_gcs.display.rerun_display import read_series

    port = free_port()
    gcs = start_gcs(tmp_path, port, 16.0)
    wait_bound(gcs, port)
    gcs.emu = start_emu(tmp_path / "emu.log", port, 22.0)
    try:
        assert wait_for_line(tmp_path / "gcs.out", "engaged:", 30.0), (tmp_path / "gcs.out").read_text()
        time.sleep(4.0)
        gcs.send_signal(signal.SIGSTOP)  # what a busy machine does to a process, for 2 s
        time.sleep(2.0)
        gcs.send_signal(signal.SIGCONT)
        summary = finish(gcs, 60.0)
    finally:
        gcs.send_signal(signal.SIGCONT)
        stop(gcs, gcs.emu)
    h = summary["health"]
    assert h["episodes"]["station overloaded"] >= 1 and h["worst_late_s"] >= 1.5, h
    assert summary["backlog_dropped"] >= 20, summary["backlog_dropped"]  # 2 s of telemetry waited
    assert any(e["text"].startswith("station overloaded") for e in summary["events"])
    # every tick in the recording: a command other than the 1 g hold only from a sample within the bound
    t_age, age = read_series(tmp_path / "run.rrd", "/link/sample_age_s")
    t_cmd, n_yc = read_series(tmp_path / "run.rrd", "/ctrl/n_yc")
    assert np.array_equal(t_age, t_cmd) and len(t_cmd) == summary["ticks"]
    flown = n_yc != 1.0
    assert flown.sum() >= 20  # however busy the machine: the station flew, between the holds
    assert np.all(age[flown] <= summary["sample_age_bound_s"]), age[flown].max()
    assert summary["status"] is not None and "time_in_status_s" in h


class ForgingRelay(threading.Thread):
    """emu -> relay -> rps-gcs and back on 127.0.0.1; after ``forge_after_s`` every TIMESYNC
    reply from the vehicle gets ``shift_s`` added to its tc1 (re-packed: the link is unsigned)."""

    def __init__(self, gcs_port: int, shift_s: float, duration_s: float):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.gcs = ("127.0.0.1", gcs_port)
        self.shift_ns = int(shift_s * 1e9)
        self.forge_at = float("inf")  # set by the test once the station flies
        self.t_end = time.monotonic() + duration_s
        self.vehicle = None
        self.rx = mavlink.MAVLink(None)
        self.rx.robust_parsing = True
        self.first_forged_wall_s: float | None = None
        self.forged = 0

    def run(self) -> None:
        for _ in range(200_000):  # bounded in count and in time
            if time.monotonic() > self.t_end:
                break
            ready, _, _ = select.select([self.sock], [], [], 0.1)
            if not ready:
                continue
            data, addr = self.sock.recvfrom(65535)
            if addr == self.gcs:
                if self.vehicle is not None:
                    self.sock.sendto(data, self.vehicle)
                continue
            self.vehicle = addr
            self.sock.sendto(self._forged(data) if time.monotonic() >= self.forge_at else data, self.gcs)
        self.sock.close()

    def _forged(self, data: bytes) -> bytes:
        msgs = self.rx.parse_buffer(data) or []
        if not any(m.get_type() == "TIMESYNC" and m.tc1 != 0 for m in msgs):
            return data
        out = b""
        for m in msgs:
            if m.get_type() == "TIMESYNC" and m.tc1 != 0:
                cap = FrameCapture()
                mav = mavlink.MAVLink(cap, srcSystem=m.get_srcSystem(), srcComponent=m.get_srcComponent())
                mav.seq = m.get_seq()
                mav.send(mav.timesync_encode(m.tc1 + self.shift_ns, m.ts1))
                out += cap.buf
                self.forged += 1
                if self.first_forged_wall_s is None:
                    self.first_forged_wall_s = time.time()
            else:
                out += bytes(m.get_msgbuf())
        return out


@pytest.mark.parametrize("shift_s", [3.0, -3.0])
def test_a_forged_timesync_is_link_suspect_within_2_s(tmp_path, shift_s):
    port = free_port()
    gcs = start_gcs(tmp_path, port, 20.0)
    wait_bound(gcs, port)
    relay = ForgingRelay(port, shift_s, duration_s=40.0)
    relay.start()
    gcs.emu = start_emu(tmp_path / "emu.log", relay.port, 30.0)  # the emulator talks to the relay
    try:
        assert wait_for_line(tmp_path / "gcs.out", "engaged:", 30.0), (tmp_path / "gcs.out").read_text()
        relay.forge_at = time.monotonic() + 2.0  # mid-flight
        summary = finish(gcs, 60.0)
    finally:
        stop(gcs, gcs.emu)
        relay.join(timeout=30)
    assert relay.forged >= 3 and relay.first_forged_wall_s is not None
    suspect = [e for e in summary["events"] if e["text"].startswith("link suspect")]
    assert suspect, [e["text"] for e in summary["events"]]
    said_wall_s = summary["unix_at_zero_s"] + suspect[0]["t_s"]
    print(f"forged {shift_s:+.0f} s: link suspect {said_wall_s - relay.first_forged_wall_s:.3f} s after the "
          f"relay sent the first forged reply; {summary['clock_offset_leaps_refused']} leaps refused of "
          f"{relay.forged} forged; status {summary['status']}, IAE {summary['iae_theta_rad_s']}")
    assert said_wall_s - relay.first_forged_wall_s <= 2.0, said_wall_s - relay.first_forged_wall_s
    assert "leapt" in suspect[0]["text"]
    # every forged reply that reached the station before it stopped is refused (the last few may not)
    assert summary["clock_offset_leaps_refused"] >= relay.forged // 2 and summary["clock_offset_leaps_refused"] >= 3
    assert summary["engaged_at_s"] is not None and summary["status"] in ("settled", "limit_cycle"), summary["status"]
    assert summary["samples_over_age"] == 0  # the last good offset kept: the real samples stay fresh
