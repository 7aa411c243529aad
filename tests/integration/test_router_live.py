"""The station behind a router: rps-emu -> MAVProxy -> rps-gcs, and a second listener on MAVProxy's
other output (where QGroundControl would be), all real processes on 127.0.0.1, as the README's
"Behind a router" section runs them. The flight works through the router, the listener sees the
vehicle and can ask it the names of its modes (the standard modes protocol), and MAVProxy's own
console reads the emulator right: no ArduPlane mode names, no fence breach, no FTP time-out."""

from __future__ import annotations

import importlib.util
import re
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import development as dev  # it has AVAILABLE_MODES, CURRENT_MODE

from rps_gcs.mavlink.modes import PLANE_MODES, RPS_MODES
from rps_vehicle_emu.emu.modes import Mode
from tests.support.procs import (HOST, can_realtime, free_port, realtime, start, start_emu, start_gcs, stop, summary,
                                 wait_bound)

# Alone (make test's second part), as tests/integration/test_gcs_loop.py: the flight's settling and
# its measured round trip are what a loaded machine spoils.
pytestmark = [pytest.mark.exclusive,
              pytest.mark.skipif(importlib.util.find_spec("MAVProxy") is None,
                                 reason="MAVProxy is not installed (make install adds it: requirements-peers.txt)")]

FLIGHT_S = 24.0
LISTENER_SYSID = 254  # not the station's 255: a second ground station beside it


class Listener:
    """A second ground station on MAVProxy's other --out: it binds its port, hears what MAVProxy
    forwards, and asks the vehicle through MAVProxy for its modes (as QGroundControl does)."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((HOST, 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.mav = dev.MAVLink(None, LISTENER_SYSID, 190)
        self.mav.robust_parsing = True
        self.router: tuple[str, int] | None = None  # MAVProxy's output socket, learned from its first datagram
        self.heartbeats: list = []
        self.current_modes: list[int] = []
        self.mode_names: dict[int, str] = {}
        self.asked = False

    def listen(self, until, timeout_s: float, max_datagrams: int = 100_000) -> None:
        """Take datagrams until ``until()`` or ``timeout_s``; bounded in count and time."""
        deadline = time.monotonic() + timeout_s
        for _ in range(max_datagrams):
            if until() or time.monotonic() > deadline:
                return
            try:
                data, self.router = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            for m in self.mav.parse_buffer(data) or []:
                self._take(m)
            if not self.asked and self.heartbeats:
                self.asked = True  # AVAILABLE_MODES, all of them (MAV_CMD_REQUEST_MESSAGE param2 = 0)
                ask = self.mav.command_long_encode(1, 1, dev.MAV_CMD_REQUEST_MESSAGE, 0,
                                                   dev.MAVLINK_MSG_ID_AVAILABLE_MODES, 0, 0, 0, 0, 0, 0)
                self.sock.sendto(ask.pack(self.mav), self.router)

    def _take(self, m) -> None:
        if m.get_srcSystem() != 1:
            return
        kind = m.get_type()
        if kind == "HEARTBEAT":
            self.heartbeats.append(m)
        elif kind == "CURRENT_MODE":
            self.current_modes.append(m.custom_mode)
        elif kind == "AVAILABLE_MODES":
            self.mode_names[m.custom_mode] = m.mode_name

    def modes(self) -> set[int]:
        return {m.custom_mode for m in self.heartbeats}


def start_mavproxy(tmp_path: Path, master_port: int, *outs: int) -> subprocess.Popen:
    """MAVProxy headless with its default modules (those that said "fence breach" and timed FTP out).
    In the flight's path, so at the real-time priority the flight's own processes take where
    permitted (busy_host.realtime): MAVProxy has no such option, chrt gives it (a select loop)."""
    args = ["MAVProxy.mavproxy", "--master", f"udpin:{HOST}:{master_port}",
            *(a for port in outs for a in ("--out", f"udpout:{HOST}:{port}")),
            "--daemon", "--non-interactive", f"--state-basedir={tmp_path}"]
    prefix = ("chrt", "--fifo", "20") if can_realtime() and shutil.which("chrt") else ()
    return start("mavproxy", args, tmp_path / "mavproxy.out", prefix, cwd=tmp_path)


def test_a_flight_through_mavproxy_with_a_second_listener(tmp_path):
    master, station = free_port(), free_port()
    listener = Listener()
    mp = start_mavproxy(tmp_path, master, station, listener.port)
    gcs = emu = None
    try:
        wait_bound(mp, master)
        gcs = start_gcs(tmp_path / "gcs", station, FLIGHT_S, extra=realtime())
        time.sleep(0.3)
        emu = start_emu(tmp_path / "emu.log", f"udpout:{HOST}:{master}", FLIGHT_S + 60, extra=realtime())
        listener.listen(lambda: gcs.poll() is not None, FLIGHT_S + 60)
        gcs.wait(timeout=30)
        # the station is gone: the vehicle's failsafe follows, and MAVProxy announces it
        listener.listen(lambda: Mode.FAILSAFE in listener.modes()
                        and f"Mode({int(Mode.FAILSAFE)})" in mp.log.read_text(), 20.0)
    finally:
        stop(gcs, emu, mp)
        listener.sock.close()
    s = summary(tmp_path / "gcs")
    console = mp.log.read_text(errors="replace")

    # the flight works through the router
    assert s["status"] == "settled", s
    assert s["final_abs_error_rad"] < 0.02 and s["internal_errors"] == 0
    assert s["measured_rtt_s"] == pytest.approx(0.5, abs=0.08)
    assert s["counters"]["rx_bad"] == 0

    # the second listener sees the vehicle, by its own numbers, and learns their names
    assert len(listener.heartbeats) >= FLIGHT_S / 2
    assert {m.autopilot for m in listener.heartbeats} == {dev.MAV_AUTOPILOT_GENERIC}
    assert {Mode.REMOTE, Mode.FAILSAFE} <= listener.modes() <= set(RPS_MODES)
    assert listener.mode_names == RPS_MODES
    assert Mode.REMOTE in listener.current_modes

    # MAVProxy's console: the modes as numbers no ArduPlane table claims, never as its names
    assert f"Mode Mode({int(Mode.REMOTE)})" in console and f"Mode Mode({int(Mode.FAILSAFE)})" in console
    named = re.findall(r"\bMode (\S+)", console) + re.findall(r"^(\S+)> ", console, flags=re.M)  # said; the prompt
    assert named and not set(named) & set(PLANE_MODES.values()), named
    assert "fence breach" not in console
    assert "FTP: request timed out" not in console
    # PARAM_* after the NAK; MAVProxy may print it after its prompt, on the prompt's line
    assert re.search(r"^(?:\S+> )?Received \d+ parameters$", console, flags=re.M), console
    assert "ARMED" in console.split() and "DISARMED" not in console  # the vehicle flies, engine on
