"""Engaging ArduPlane out of a banked LOITER: roll only (wings level, pitch and throttle left to
ArduPlane) until the measured bank has been level for ROLL_OUT_HOLD_S, then pitch and thrust from
the station, the pitch starting at the measured one. The station holds level 1 g meanwhile and
restarts its reference at the flight-path angle found when pitch is taken (process.watch)."""

from __future__ import annotations

import math

import pytest

from rps_gcs.adapters.ardupilot import (ROLL_OUT_HOLD_S, TYPE_MASK_ROLL_ONLY, TYPE_MASK_ROLL_PITCH_THRUST,
                                        ardupilot_taken_axes)
from rps_vehicle_emu.emu.ardupilot import euler_pitch
from tests.support.ardupilot_adapter import adapter, view


def test_the_roll_out_mask_takes_roll_alone_and_leaves_pitch_and_throttle():
    assert ardupilot_taken_axes(TYPE_MASK_ROLL_ONLY) == (True, False, False)
    assert TYPE_MASK_ROLL_ONLY & 0x40  # THROTTLE_IGNORE: TECS keeps the throttle


def test_pitch_is_taken_only_after_the_wings_were_level_for_the_hold_time():
    ad = adapter(rolled_out=False, throttle="station")
    dt, t, masks = 0.02, 0.0, []
    bank = [math.radians(30.0 - 60.0 * k * dt) if k * dt < 0.5 else 0.0 for k in range(200)]
    taken_at = None
    for k, phi in enumerate(bank):
        t = k * dt
        sat, nyc = ad.command_frames(t, 1.2, view(pitch=-0.03, roll=phi))
        masks.append(sat.type_mask)
        if ad.pitch_taken_now():
            assert taken_at is None  # once
            taken_at = t
    level_from = next(k * dt for k, phi in enumerate(bank) if abs(phi) <= math.radians(3.0))
    assert taken_at == pytest.approx(level_from + ROLL_OUT_HOLD_S, abs=dt + 1e-9)
    first_pitch = masks.index(TYPE_MASK_ROLL_PITCH_THRUST)
    assert (set(masks[:first_pitch]) == {TYPE_MASK_ROLL_ONLY}
            and set(masks[first_pitch:]) == {TYPE_MASK_ROLL_PITCH_THRUST})
    assert ad.flying_pitch


def test_the_first_pitch_is_the_measured_one_and_a_bank_again_restarts_the_timer():
    ad = adapter(rolled_out=False)
    ad.command_frames(0.0, 1.0, view(roll=0.0))
    ad.command_frames(0.3, 1.0, view(roll=math.radians(10.0)))  # not level: the timer starts again
    ad.command_frames(0.4, 1.0, view(roll=0.0))
    assert not ad.flying_pitch and ad.command_frames(0.8, 1.0, view(roll=0.0))[0].type_mask == TYPE_MASK_ROLL_ONLY
    sat, _ = ad.command_frames(0.9, 1.0, view(pitch=-0.04, roll=0.0))
    assert ad.flying_pitch and euler_pitch(sat.q) == pytest.approx(-0.04, abs=1e-9)


def test_a_stopped_stream_rolls_out_again_and_the_stall_recovery_needs_none():
    ad = adapter()
    ad.reset()  # the station stopped streaming (failsafe): the vehicle may be banked on return
    assert not ad.flying_pitch
    ad.apply_param("AIRSPEED_MIN", 20.0)  # guard 22 m/s: at 15 m/s the recovery flies, pitch included
    sat, _ = ad.command_frames(0.0, 1.0, view(airspeed=15.0, roll=math.radians(30.0)))
    assert ad.protecting and ad.flying_pitch and sat.type_mask == TYPE_MASK_ROLL_PITCH_THRUST
