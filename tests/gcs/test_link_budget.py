"""The telemetry rate the station asks for on a slow link (rps_gcs.session.budget, pure)."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.adapters import VehicleView, make_adapter
from rps_gcs.config.gcs import GcsFile
from rps_gcs.connection import parse_connection
from rps_gcs.process import fit_telemetry
from rps_gcs.session.budget import (COMMAND_IDS, LinkBudget, end_notices, frame_bytes, frames_bytes, link_budget,
                                    plan_rates)

RPS = make_adapter("rps").wanted  # LOCAL_POSITION_NED, HIGHRES_IMU, ATTITUDE, VFR_HUD
SERIAL_57600 = LinkBudget(5760.0, "serial 57600 baud, 8N1")


def test_frame_sizes_are_mavlink2s_largest_and_a_packed_frame_is_never_longer():
    assert frame_bytes(mavlink.MAVLINK_MSG_ID_HEARTBEAT) == 21  # 10 + 9 + 2
    assert frame_bytes(mavlink.MAVLINK_MSG_ID_HEARTBEAT, signed=True) == 34
    assert frames_bytes(RPS) == 40 + 75 + 40 + 32
    mav = mavlink.MAVLink(None, 1, 1)
    imu = mavlink.MAVLink_highres_imu_message(2**63, *([1.5] * 13), 0xFFFF, 7)  # every byte non-zero
    assert len(imu.pack(mav)) == frame_bytes(mavlink.MAVLINK_MSG_ID_HIGHRES_IMU)


def test_the_budget_is_the_configured_one_else_a_serial_ports_baud_else_none():
    assert link_budget("serial", 57600, None) == SERIAL_57600
    assert link_budget("serial", 57600, 2000.0).bytes_per_s == 2000.0
    assert link_budget("udpin", 14550, None).bytes_per_s is None


def test_a_57600_baud_radio_gets_the_highest_ladder_rate_that_fits_its_share():
    plan = plan_rates(50.0, (RPS,), SERIAL_57600, 0.75, 50.0, 1.0, 2.0)
    assert plan.rate_hz == 20.0  # 25 Hz would be 4 675 B/s, over 0.75 * 5 760 = 4 320
    assert plan.telemetry_Bps == 187 * 20 and plan.fits and plan.uplink_fits
    (text, level, _), = plan.notices()
    assert level == "INFO" and "telemetry 4 streams at 20 Hz = 3740 B/s of 4320 B/s (75%)" in text
    assert "50 Hz would be 9350 B/s" in text
    fast = plan_rates(50.0, (RPS,), link_budget("serial", 115200, None), 0.75, 50.0, 1.0, 2.0)
    assert fast.rate_hz == 40.0
    assert plan_rates(30.0, (RPS,), LinkBudget(1e9, "x"), 0.75, 50.0, 1.0, 2.0).rate_hz == 30.0  # the asked rate


def test_without_a_budget_the_configured_rate_is_asked_and_nothing_is_said():
    plan = plan_rates(50.0, (RPS,), LinkBudget(None, "udpin"), 0.75, 50.0, 1.0, 2.0)
    assert plan.rate_hz == 50.0 and plan.notices() == [] and plan.fits
    assert end_notices(plan, 1.0, 1.0, 0.25, 0.25) == []


def test_a_link_too_slow_for_anything_flies_the_lowest_rate_and_warns_for_each_direction():
    plan = plan_rates(50.0, (RPS,), LinkBudget(150.0, "link.bandwidth_Bps"), 0.75, 50.0, 1.0, 2.0)
    assert plan.rate_hz == 1.0 and not plan.fits and not plan.uplink_fits
    levels = [level for _, level, _ in plan.notices()]
    assert levels == ["INFO", "WARN", "WARN"]


def test_signing_adds_its_13_bytes_to_every_frame():
    plain = plan_rates(50.0, (RPS,), SERIAL_57600, 0.75, 50.0, 1.0, 2.0)
    signed = plan_rates(50.0, (RPS,), SERIAL_57600, 0.75, 50.0, 1.0, 2.0, signed=True)
    assert signed.set_bytes == plain.set_bytes + 4 * 13 and signed.rate_hz == 10.0


def test_every_adapter_sends_only_the_commands_the_uplink_estimate_counts():
    view = VehicleView(1, 1, 22.0, 0.0, 0.0, 0.0, 22.0)
    for kind in ("rps", "ardupilot", "px4"):
        adapter = make_adapter(kind)
        sent = {m.id for i in range(50) for m in adapter.command_frames(0.02 * i, 1.0, view)}
        assert sent and sent <= set(COMMAND_IDS), kind


@pytest.mark.parametrize("kind, rate", [("auto", 20.0), ("ardupilot", 25.0)])
def test_the_process_flies_the_fitted_rate_everywhere_the_config_is_read(kind, rate):
    cfg = GcsFile().model_copy(update={"adapter": GcsFile().adapter.model_copy(update={"kind": kind})})
    fitted, plan = fit_telemetry(cfg, parse_connection("/dev/ttyUSB0:57600"), signed=False)
    assert plan.rate_hz == rate and fitted.station.telemetry_rate_hz == rate  # auto: the largest set counts
    assert fitted.station.control_rate_hz == cfg.station.control_rate_hz and fitted.link == cfg.link
    same, udp = fit_telemetry(cfg, parse_connection("udpin:127.0.0.1:14550"), signed=False)
    assert same is cfg and udp.rate_hz == 50.0


def test_the_end_line_says_what_the_link_carried_and_the_measured_downlink():
    plan = plan_rates(50.0, (RPS,), SERIAL_57600, 0.75, 50.0, 1.0, 2.0)
    (text, _, _), = end_notices(plan, 3770.0, 19.3, 0.278, 0.25)
    assert "received 3770 B/s of 5760 B/s, 19.3 samples/s (asked 20 Hz" in text
    assert "measured downlink 0.278 s (link.downlink_delay_s 0.250 s)" in text
