"""rps-emu --gcs repeated: every station named gets the telemetry (QGroundControl beside rps-gcs)."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

BIN = Path(sys.executable).parent


def _listener() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.2)
    return s


def test_two_gcs_outputs_both_hear_the_vehicle(tmp_path):
    a, b = _listener(), _listener()
    emu = subprocess.Popen([str(BIN / "rps-emu"), "--gcs", f"udp:127.0.0.1:{a.getsockname()[1]}",
                            "--gcs", f"udpout:127.0.0.1:{b.getsockname()[1]}", "--duration", "4"],
                           cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    heard = {0: set(), 1: set()}
    parsers = {0: mavlink.MAVLink(None), 1: mavlink.MAVLink(None)}
    t_end = time.monotonic() + 20
    try:
        while time.monotonic() < t_end and not all("HEARTBEAT" in h for h in heard.values()):
            for i, s in enumerate((a, b)):
                try:
                    data = s.recv(65536)
                except socket.timeout:
                    continue
                for m in parsers[i].parse_buffer(data) or []:
                    heard[i].add(m.get_type())
    finally:
        _, err = emu.communicate(timeout=30)
    assert "HEARTBEAT" in heard[0] and "HEARTBEAT" in heard[1], (heard, err)
    assert emu.returncode == 0 and err.startswith("rps-emu: ready on udpout:127.0.0.1:"), err
    assert ", plant 500 Hz: the paper's model" in err.splitlines()[0], err
