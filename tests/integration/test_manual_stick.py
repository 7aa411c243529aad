"""A live stick: MANUAL_CONTROL sent to the station's pilot port flies the emulator."""

import json
import os
import socket
import subprocess
import sys
import time

from rps_gcs.display.rerun_display import DEG, read_series
from tests.support.procs import CONFIGS, free_port, realtime, start_emu, stop, wait_bound

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink


class _Cap:
    def __init__(self):
        self.frames = []

    def write(self, b):
        self.frames.append(bytes(b))


def test_stick_back_climbs(tmp_path):
    port, pilot_port = free_port(), free_port()
    gcs = subprocess.Popen([sys.executable, "-m", "rps_gcs.cli", "--config", str(CONFIGS / "gcs.toml"),
                            "--connect", f"udpin:127.0.0.1:{port}", "--out", str(tmp_path), "--duration", "12",
                            "--pilot", f"udpin:127.0.0.1:{pilot_port}", "--set", "pilot.source=manual_control",
                            *realtime()],  # real-time where permitted (busy_host.realtime): it counts and climbs
                           stdout=(tmp_path / "gcs.out").open("w"), stderr=subprocess.STDOUT)
    time.sleep(0.3)
    emu = start_emu(tmp_path / "emu.log", port, 20, "delay 100ms", "delay 100ms", extra=realtime())
    cap = _Cap()
    joystick = mavlink.MAVLink(cap, srcSystem=255, srcComponent=190)  # as QGroundControl's joystick
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        # the 10 s of stick begin once the station listens for it: its start-up on a busy host
        # takes seconds that its --duration does not count (a loaded run received 0 of ~100)
        wait_bound(gcs, pilot_port, timeout_s=30.0)
        t_end = time.monotonic() + 10.0
        for _ in range(200):  # 10 Hz for at most 10 s
            if time.monotonic() > t_end:
                break
            joystick.send(joystick.manual_control_encode(1, -1000, 0, 500, 0, 0))  # full back stick
            sock.sendto(cap.frames.pop(), ("127.0.0.1", pilot_port))
            time.sleep(0.1)
        gcs.wait(timeout=30)
    finally:
        sock.close()
        stop(gcs, emu)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["manual_control_received"] > 50
    _, ref = read_series(tmp_path / "run.rrd", "/fpa/ref")
    _, delayed = read_series(tmp_path / "run.rrd", "/fpa/delayed")
    assert ref[-1] > 0.8 * 0.35 * DEG  # the prefiltered stick command, full scale 0.35 rad
    assert delayed[-1] > 5.0  # and the vehicle climbs after it (degrees)
