"""rps-emu -> a 57 600 baud radio -> rps-gcs over a pseudo-terminal pair (issue 31, item 6).

Real processes, real MAVLink bytes through two ptys joined by socat; the radio (its rate and its
buffer) is the emulator's netem link both ways (tests/support/serial_link.py). One flight as a
user flies it (the station fits its telemetry to the port's baud), one with the budget lifted so
the station asks for the configured 50 Hz: the radio's buffer overflows, and both ends count it.
"""

from __future__ import annotations

import importlib.util

import pytest

from tests.support.procs import emu_stats, finish
from tests.support.serial_link import BAUD, RADIO_BUFFER_FRAMES, fly_over_radio, pty_pair, socat

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(socat() is None, reason="needs socat for the pty pair (apt-get install socat)"),
              pytest.mark.skipif(importlib.util.find_spec("serial") is None, reason="needs pyserial")]

FLIGHT_S = 24.0


@pytest.fixture(scope="module")
def radio_flights(tmp_path_factory):
    base = tmp_path_factory.mktemp("radio")
    with pty_pair(base / "fit") as fit_ends, pty_pair(base / "over") as over_ends:
        fit = fly_over_radio(base / "fit", *fit_ends, FLIGHT_S)
        over = fly_over_radio(base / "over", *over_ends, FLIGHT_S, sets=("link.bandwidth_Bps=1e9",))
        flights = {name: (base / name, finish(p, 90), emu_stats(p.emu.log)) for name, p in
                   (("fit", fit), ("over", over))}
    return flights


def test_station_fits_its_telemetry_to_the_serial_baud_and_settles(radio_flights):
    out, s, emu = radio_flights["fit"]
    lb = s["link_budget"]
    assert lb["budget_Bps"] == BAUD / 10 and lb["source"].startswith("serial 57600 baud")
    assert lb["asked_hz"] == 50.0 and lb["rate_hz"] < 50.0  # 50 Hz of four streams is 9 350 B/s
    assert lb["telemetry_Bps"] <= lb["share"] * lb["budget_Bps"] and lb["fits"] and lb["uplink_fits"]
    assert lb["rx_Bps"] <= lb["budget_Bps"]  # what the radio carried (every frame the vehicle sent)
    assert s["status"] == "settled", s["status"]
    assert s["iae_theta_rad_s"] is not None and s["internal_errors"] == 0
    assert s["counters"]["rx_bad"] == 0  # bytes split across reads reassemble into frames
    log = (out / "gcs.out").read_text()
    assert f"link budget {BAUD // 10} B/s each way (serial 57600 baud, 8N1): telemetry 4 streams at " \
           f"{lb['rate_hz']:g} Hz" in log
    assert "link budget: received" in log  # the end-of-run line: what the link carried
    assert emu is not None and emu["links"]["uplink_serial"]["delivered"] > 0  # commands came by serial


def test_telemetry_over_the_budget_fills_the_radio_and_is_counted(radio_flights):
    _, fit, fit_emu = radio_flights["fit"]
    _, s, emu = radio_flights["over"]
    lb = s["link_budget"]
    assert lb["rate_hz"] == 50.0 and lb["budget_Bps"] == 1e9  # lifted: asked for what the config says
    down = emu["links"]["downlink"]
    assert down["dropped_limit"] > 0  # the radio's buffer overflowed: frames lost
    assert fit_emu["links"]["downlink"]["dropped_limit"] < down["dropped_limit"]
    assert down["queued"] <= RADIO_BUFFER_FRAMES
    assert s["link_budget"]["samples_per_s"] < 0.9 * 50.0  # asked 50 Hz, got what the radio carried
