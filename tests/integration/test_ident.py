"""rps-ident against real processes on 127.0.0.1 (no SITL needed): the excitation flight through the
emulator's ArduPlane personality and a 250 ms link each way, the fit from its own tlog, and the
profile the station then loads. The emulated ArduPlane is not a first-order load response (its
GUIDED pitch follower is slow on a 246 m/s airframe), so the fit is poor and rps-ident must SAY so;
the SITL test (tests/sitl) is where the fit quality is asserted."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from rps_gcs.airframe import load_profile
from rps_gcs.ident.tlog import read_tlog, timing
from tests.support.procs import CONFIGS, free_port, realtime, stop

pytestmark = pytest.mark.slow


def test_ident_flies_the_emulator_through_the_link_and_writes_a_profile(tmp_path):
    port = free_port()
    ident = subprocess.Popen(
        [sys.executable, "-m", "rps_gcs.ident", "fly", "--config", str(CONFIGS / "gcs.toml"), "--connect",
         f"udpin:127.0.0.1:{port}", "--out", str(tmp_path / "ident"), "--profile-out", str(tmp_path / "p.toml"),
         "--engage", "--start-s", "2", "--set", "adapter.kind=ardupilot", "--set", "predictor.horizon=measured",
         "--name", "emulated-arduplane", *realtime()], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(0.3)
    emu = subprocess.Popen([sys.executable, "-m", "rps_vehicle_emu.emu.cli", "--json",
                            "--config", str(CONFIGS / "emu.toml"),
                            "--gcs", f"udpout:127.0.0.1:{port}", "--duration", "60", "--uplink", "delay 250ms",
                            "--downlink", "delay 250ms", "--personality", "ardupilot", "--set", "stats.interval_s=0",
                            # both real-time where permitted: at normal priority beside two CPU hogs
                            # the station's ticks were 59 ms late (p99) and the fit found too little
                            # overlap of commands and samples
                            *realtime()],
                           stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        text, _ = ident.communicate(timeout=90)
    finally:
        stop(ident, emu)
    assert ident.returncode == 0, text
    prof = load_profile(tmp_path / "p.toml")  # what rps-gcs will read
    assert prof.name == "emulated-arduplane" and abs(prof.V_trim_mps - 246.0) < 3.0
    assert "T_bar = " in text and "R^2" in text
    if prof.fit_r2 < 0.5:
        assert "WARNING: the model explains less than half" in text
    # timestamps, not arrival times: the tlog's own TIMESYNC puts the uplink at the netem's 250 ms
    tm = timing(read_tlog(tmp_path / "ident" / "gcs.tlog"))
    assert abs(tm.uplink_s - 0.25) < 0.03 and abs(tm.downlink_s - 0.25) < 0.03, tm
    summary = json.loads((tmp_path / "ident" / "summary.json").read_text())
    assert summary["mode"]["confirmed"] and summary["mode"]["before"] == 5  # GUIDED taken, MANUAL handed back
    assert any("handing back custom_mode 5" in e["text"] for e in summary["events"])
    # the same tlog, fitted again offline, gives the same profile
    again = subprocess.run([sys.executable, "-m", "rps_gcs.ident", "tlog", str(tmp_path / "ident" / "gcs.tlog"),
                            "--profile-out", str(tmp_path / "again.toml"), "--name", "emulated-arduplane"],
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 0, again.stderr
    assert load_profile(tmp_path / "again.toml").T_bar_s == pytest.approx(prof.T_bar_s, rel=1e-6)


def test_ident_refuses_a_bad_amplitude_and_a_missing_tlog(tmp_path):
    r = subprocess.run([sys.executable, "-m", "rps_gcs.ident", "fly", "--out", str(tmp_path), "--profile-out",
                        str(tmp_path / "p.toml"), "--amplitude-g", "3"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "bounded excitation" in r.stderr
    r = subprocess.run([sys.executable, "-m", "rps_gcs.ident", "tlog", str(tmp_path / "none.tlog"), "--profile-out",
                        str(tmp_path / "p.toml")], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "no such file" in r.stderr
