"""rps-gcs flying ArduPlane SITL through its serial port (issue 31, item 6): SITL's SERIAL1 is a
pseudo-terminal (``--serial1 uart:/dev/pts/N:57600``), the station opens the other end of a socat
pty pair, and fits its telemetry to the 57 600 baud budget. No rps-netem: a pty carries bytes as
fast as they come, so the link is SITL's own (the radio is flown with rps-emu:
tests/integration/test_serial_radio.py). Skipped with the reason without SITL, root or socat.
"""

from __future__ import annotations

import shutil

import pytest

from arduplane_flight import ARDUPLANE_MARKS, flight  # the same flight runner and marks

pytestmark = [*ARDUPLANE_MARKS,
              pytest.mark.skipif(shutil.which("socat") is None,
                                 reason="needs socat for the pty pair (apt-get install socat)")]


def test_station_flies_arduplane_over_a_57600_baud_serial_port(tmp_path):
    r = flight(tmp_path, "step", 0, "--serial")
    assert r["serial1"].startswith("uart:/dev/pts/") and r["serial1"].endswith(":57600")
    st, m = r["station"], r["metrics"]
    lb = st["link_budget"]
    assert lb["source"] == "serial 57600 baud, 8N1" and lb["budget_Bps"] == 5760.0
    # gcs_arduplane.toml asks 40 Hz: four ArduPlane streams at 40 Hz are 5 920 B/s, over the budget
    assert lb["asked_hz"] == 40.0 and lb["rate_hz"] < 40.0 and lb["fits"]
    assert st["adapter"] == "ardupilot" and st["counters"]["rx_bad"] == 0
    assert m["engaged"] and m["samples_last_10s"] > 5 * lb["rate_hz"], m
    assert st["status"] == "settled", st["status"]
    assert m["mean_abs_error_last_10s_rad"] < 0.02, m
    assert st["mode"]["before"] == 12 and m["mode_after_exit"] == 12, m  # LOITER handed back
