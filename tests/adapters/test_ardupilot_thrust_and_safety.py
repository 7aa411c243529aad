"""The ardupilot adapter's airspeed hold, the limits it reads from the autopilot, its stall
protection and its refusal to put a non-finite value on the wire (pure)."""

from __future__ import annotations

import math

import pytest

from rps_gcs.adapters.ardupilot import (TYPE_MASK_ROLL_PITCH_THRUST, ArduPilotAdapter, PitchLimits,
                                        ardupilot_taken_axes)
from rps_gcs.control.speed_hold import SpeedHoldParams
from rps_vehicle_emu.emu.ardupilot import euler_pitch
from tests.support.ardupilot_adapter import SITL_PARAMS, adapter, view

def test_station_throttle_sends_thrust_with_roll_and_pitch_from_q():
    assert TYPE_MASK_ROLL_PITCH_THRUST == 0x84
    assert ardupilot_taken_axes(0x84) == (True, True, False)
    assert not 0x84 & 0x40  # THROTTLE_IGNORE clear: ArduPlane takes `thrust` (mode_guided.cpp)
    sat, _ = adapter().command_frames(0.0, 1.0, view())
    assert sat.type_mask == 0x84 and sat.thrust == pytest.approx(0.5)  # TRIM_THROTTLE at AIRSPEED_CRUISE
    ad = adapter(throttle="autopilot")
    assert ad.command_frames(0.0, 1.0, view())[0].type_mask == 0xC4


def test_limits_are_the_autopilots_intersected_with_the_stations():
    ad = ArduPilotAdapter(PitchLimits(math.radians(-25.0), math.radians(20.0)), require_params=True)
    assert set(ad.missing_params()) == {"PTCH_LIM_MAX_DEG", "PTCH_LIM_MIN_DEG", "ROLL_LIMIT_DEG", "AIRSPEED_MIN"}
    for name, value in SITL_PARAMS.items():
        assert ad.apply_param(name, value)
    assert ad.missing_params() == ()
    assert math.degrees(ad.limits.min_rad) == pytest.approx(-20.0)  # the autopilot's, tighter
    assert math.degrees(ad.limits.max_rad) == pytest.approx(20.0)  # the station's, tighter
    assert not ad.apply_param("SOMETHING_ELSE", 1.0)
    old = ArduPilotAdapter(require_params=True)  # ArduPlane before 4.5: centidegrees, other names
    for name, value in {"LIM_PITCH_MAX": 1500.0, "LIM_PITCH_MIN": -1000.0, "LIM_ROLL_CD": 4500.0,
                        "ARSPD_FBW_MIN": 9.0}.items():
        old.apply_param(name, value)
    assert old.missing_params() == () and math.degrees(old.limits.min_rad) == pytest.approx(-10.0)
    assert old.stall_guard_mps == pytest.approx(11.0)


def test_stall_protection_noses_down_at_full_thrust_until_the_speed_is_back():
    ad = adapter(stall_margin_mps=2.0)
    assert ad.stall_guard_mps == pytest.approx(12.0)
    ad.command_frames(0.0, 1.0, view(pitch=0.2, airspeed=15.0))
    sat, _ = ad.command_frames(0.02, 1.5, view(pitch=0.05, airspeed=11.5))  # below AIRSPEED_MIN + 2
    assert ad.protecting and ad.protections == 1
    assert euler_pitch(sat.q) == pytest.approx(math.radians(-5.0)) and sat.thrust == 1.0
    assert sat.q[1] == 0.0  # wings level
    ad.command_frames(0.04, 1.5, view(pitch=0.0, airspeed=14.0))
    assert ad.protecting  # hysteresis: 3 m/s over the guard
    ad.command_frames(0.06, 1.0, view(pitch=0.0, airspeed=15.5))
    assert not ad.protecting and ad.protections == 1


@pytest.mark.parametrize("bad", [{"pitch": float("nan")}, {"roll": float("inf")}, {"gamma": float("nan")}])
def test_a_non_finite_input_sends_nothing(bad):
    ad = adapter()
    ad.command_frames(0.0, 1.0, view())
    assert ad.command_frames(0.02, 1.0, view(**bad)) == [] and ad.rejected_nonfinite == 1
    sat, nyc = ad.command_frames(0.04, float("nan"), view())  # a NaN command holds the pitch
    assert all(math.isfinite(v) for v in (*sat.q, sat.thrust, nyc.value))
    assert euler_pitch(sat.q) == pytest.approx(0.05, abs=1e-9)


def test_a_nan_airspeed_keeps_the_thrust_finite():
    ad = ArduPilotAdapter(speed_hold=SpeedHoldParams())
    sat, _ = ad.command_frames(0.0, 1.0, view(airspeed=float("nan")))
    assert math.isfinite(sat.thrust) and 0.0 <= sat.thrust <= 1.0
