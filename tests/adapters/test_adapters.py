"""The autopilot adapters, pure: what each one puts on the wire for a given n_yc."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.adapters import VehicleView, kind_for_autopilot, make_adapter
from rps_gcs.adapters.ardupilot import (GUIDED, TYPE_MASK_ROLL_PITCH_ANGLE, ArduPilotAdapter, PitchLimits,
                                        ardupilot_taken_axes)
from rps_gcs.adapters.px4 import MAIN_MODE_OFFBOARD, TYPE_MASK_RATES_THRUST, Px4Adapter, main_mode
from rps_gcs.constants import G_MPS2
from rps_gcs.mavlink.carrier import n_yc_to_pitch_rate
from rps_vehicle_emu.emu.ardupilot import euler_pitch, taken_axes

V = VehicleView(1, 1, 246.0, 0.05, 0.08, 0.0)


def test_adapter_follows_heartbeat_autopilot():
    assert kind_for_autopilot(mavlink.MAV_AUTOPILOT_GENERIC) == "rps"
    assert kind_for_autopilot(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA) == "ardupilot"
    assert kind_for_autopilot(mavlink.MAV_AUTOPILOT_PX4) == "px4"
    assert kind_for_autopilot(mavlink.MAV_AUTOPILOT_INVALID) is None
    with pytest.raises(ValueError):
        make_adapter("betaflight")


def test_ardupilot_mask_takes_roll_and_pitch_only_and_leaves_throttle():
    assert TYPE_MASK_ROLL_PITCH_ANGLE == 0xC4
    assert ardupilot_taken_axes(0xC4) == (True, True, False)  # wings level, no rudder from yaw
    assert TYPE_MASK_ROLL_PITCH_ANGLE & mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
    # the rule as ArduPlane/GCS_Mavlink.cpp writes it: 0x85 pitch only, 0x07 / 0x00 all three
    assert ardupilot_taken_axes(0x85) == (False, True, False)
    assert ardupilot_taken_axes(0x07) == (True, True, True) == ardupilot_taken_axes(0x00)
    assert taken_axes is not None and all(taken_axes(m) == ardupilot_taken_axes(m) for m in range(256))


def test_ardupilot_pitch_starts_at_measurement_and_integrates_q():
    ad = ArduPilotAdapter()
    ad.flying_pitch = True  # past the roll-out after engaging (tests/adapters/test_roll_out.py)
    assert ad.command_frames(0.0, 1.0, VehicleView(1, 1, 246.0, 0.0, None)) == []  # no pitch measured yet
    sat, nyc = ad.command_frames(0.0, 1.5, V)
    assert sat.get_type() == "SET_ATTITUDE_TARGET" and nyc.get_type() == "NAMED_VALUE_FLOAT"
    assert sat.type_mask == 0xC4 and euler_pitch(sat.q) == pytest.approx(0.08, abs=1e-9)
    sat, _ = ad.command_frames(0.02, 1.5, V)
    q = n_yc_to_pitch_rate(1.5, 246.0, 0.05)
    assert euler_pitch(sat.q) == pytest.approx(0.08 + q * 0.02, abs=1e-9)
    assert q == pytest.approx(G_MPS2 * (1.5 - math.cos(0.05)) / 246.0)


def test_ardupilot_pitch_command_stays_inside_the_limits():
    ad = ArduPilotAdapter(PitchLimits(math.radians(-25), math.radians(20), math.radians(90)))
    view = VehicleView(1, 1, 100.0, 0.0, math.radians(19.0))
    thetas = [euler_pitch(ad.command_frames(0.02 * k, 7.0, view)[0].q) for k in range(200)]
    assert max(thetas) == pytest.approx(math.radians(20.0), abs=1e-6) and ad.clamped > 0
    ad.reset()
    thetas = [euler_pitch(ad.command_frames(0.02 * k, -3.0, VehicleView(1, 1, 100.0, 0.0, -0.4))[0].q)
              for k in range(200)]
    assert min(thetas) == pytest.approx(math.radians(-25.0), abs=1e-6)


def test_ardupilot_command_cannot_run_away_from_the_measured_pitch():
    ad = ArduPilotAdapter(PitchLimits(max_lead_rad=math.radians(5)))
    for k in range(500):
        sat, _ = ad.command_frames(0.02 * k, 3.0, V)
    assert euler_pitch(sat.q) == pytest.approx(0.08 + math.radians(5), abs=1e-6)


def test_ardupilot_engage_is_guided_and_disengage_restores_the_previous_mode():
    ad = ArduPilotAdapter()
    (cmd,) = ad.engage_frames(V)
    assert cmd.command == mavlink.MAV_CMD_DO_SET_MODE and cmd.param2 == GUIDED == 15
    assert cmd.param1 == mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert ad.is_engaged_mode(15) and not ad.is_engaged_mode(5)
    assert ad.disengage_frames(V, 5)[0].param2 == 5
    assert ad.disengage_frames(V, GUIDED) == [] and ad.disengage_frames(V, None) == []


def test_px4_streams_body_rates_and_thrust_and_asks_for_offboard():
    ad = Px4Adapter()
    sat, _ = ad.command_frames(0.0, 1.3, VehicleView(1, 1, 30.0, 0.1, 0.1, roll_rad=0.2))
    assert sat.type_mask == TYPE_MASK_RATES_THRUST == 0x80  # roll/pitch rate bits clear: PX4's rate path
    assert sat.body_pitch_rate == pytest.approx(n_yc_to_pitch_rate(1.3, 30.0, 0.1, 0.2), rel=1e-6)
    assert sat.body_roll_rate == pytest.approx(-0.2, rel=1e-6) and sat.body_yaw_rate == 0.0
    assert sat.thrust == pytest.approx(0.6)
    assert ad.mode_delay_s > 1.0  # PX4 wants > 1 s of setpoints before OFFBOARD
    (cmd,) = ad.engage_frames(V)
    assert cmd.param2 == MAIN_MODE_OFFBOARD == 6
    assert ad.is_engaged_mode(6 << 16) and main_mode(6 << 16) == 6
    back = ad.disengage_frames(V, (3 << 16))  # was POSCTL
    assert back[0].param2 == 3
    assert ad.disengage_frames(V, 6 << 16)[0].param2 == 4  # was OFFBOARD already: AUTO.LOITER


def test_px4_attitude_offboard_flies_a_pitch_angle_wings_level():
    """adapter.px4_command = "attitude": mask 0x07 (PX4's attitude path: fw_att_control holds it),
    the pitch integrated from the measured one as for ArduPlane, roll 0, thrust as for rates."""
    from rps_gcs.adapters.px4 import TYPE_MASK_ATTITUDE_THRUST, Px4Settings
    from rps_vehicle_emu.emu.ardupilot import euler_pitch

    ad = Px4Adapter(Px4Settings(command="attitude"))
    view = VehicleView(1, 1, 10.0, 0.0, 0.05, roll_rad=0.2)
    sat, nyc = ad.command_frames(0.0, 1.3, view)
    assert sat.type_mask == TYPE_MASK_ATTITUDE_THRUST == 0x07 and nyc.value == pytest.approx(1.3)
    assert euler_pitch(sat.q) == pytest.approx(0.05, abs=1e-9) and sat.q[1] == 0.0  # wings level
    sat, _ = ad.command_frames(0.02, 1.3, view)
    q = n_yc_to_pitch_rate(1.3, 10.0, 0.0, 0.0)
    assert euler_pitch(sat.q) == pytest.approx(0.05 + q * 0.02, abs=1e-9) and ad.theta_cmd_rad == pytest.approx(
        0.05 + q * 0.02, abs=1e-12)
    assert sat.thrust == pytest.approx(0.6)
    assert ad.command_frames(0.04, 1.3, VehicleView(1, 1, 10.0, 0.0, float("nan"))) == []  # no NaN on the wire
    with pytest.raises(ValueError, match="command"):
        Px4Settings(command="velocity")


def test_rps_adapter_is_the_carrier():
    ad = make_adapter("rps")
    sat, nyc = ad.command_frames(1.0, 1.4, VehicleView(1, 1, 246.0, 0.05, None))
    assert sat.body_pitch_rate == pytest.approx(n_yc_to_pitch_rate(1.4, 246.0, 0.05, 0.0))
    assert nyc.value == pytest.approx(1.4)
    assert ad.holds_on_silence and not make_adapter("ardupilot").holds_on_silence
    assert not make_adapter("px4").holds_on_silence
