"""The px4 adapter's airspeed hold, the limits it reads from PX4, its pitch envelope and stall
protection (pure)."""

from __future__ import annotations

import math

import pytest

from rps_gcs.adapters import VehicleView, make_adapter
from rps_gcs.adapters.px4 import TYPE_MASK_RATES_THRUST, Px4Adapter
from rps_gcs.config.gcs import AdapterConfig
from rps_gcs.mavlink.carrier import n_yc_to_pitch_rate

SIH_PARAMS = {"FW_P_LIM_MAX": 30.0, "FW_P_LIM_MIN": -30.0, "FW_R_LIM": 50.0, "FW_AIRSPD_MIN": 7.0,
              "FW_AIRSPD_TRIM": 10.0, "FW_THR_TRIM": 0.6, "FW_THR_MAX": 1.0}


def view(pitch=0.05, airspeed=10.0, gamma=0.0, roll=0.0):
    return VehicleView(1, 1, 10.0, gamma, pitch, roll, airspeed)


def adapter(**kw) -> Px4Adapter:
    ad = make_adapter("px4", AdapterConfig(kind="px4", **kw))
    for name, value in SIH_PARAMS.items():
        assert ad.apply_param(name, value)
    return ad


def test_station_thrust_holds_the_trim_airspeed_read_from_px4():
    ad = adapter()
    sat, _ = ad.command_frames(0.0, 1.0, view())
    assert sat.type_mask == TYPE_MASK_RATES_THRUST and not sat.type_mask & 0x40  # thrust taken (fill_thrust)
    assert sat.thrust == pytest.approx(0.6)  # FW_THR_TRIM at FW_AIRSPD_TRIM, level
    slow = [ad.command_frames(0.02 * k, 1.0, view(airspeed=9.5))[0].thrust for k in range(1, 100)]
    assert slow[0] > 0.6 and slow[-1] > slow[0]  # proportional, then the integrator
    assert make_adapter("px4", AdapterConfig(kind="px4", px4_throttle="constant", px4_thrust=0.55)) \
        .command_frames(0.0, 1.0, view())[0].thrust == pytest.approx(0.55)


def test_engages_only_after_the_limits_are_read():
    ad = make_adapter("px4", AdapterConfig(kind="px4"))
    assert set(ad.missing_params()) == {"FW_P_LIM_MAX", "FW_P_LIM_MIN", "FW_R_LIM", "FW_AIRSPD_MIN"}
    assert not ad.apply_param("FW_AIRSPD_MIN", math.nan)
    assert adapter().missing_params() == ()
    assert adapter(pitch_max_deg=20.0).limits.max_rad == pytest.approx(math.radians(20.0))  # station's tighter


def test_pitch_rate_is_n_yc_inside_the_envelope_and_bounded_at_its_edge():
    ad = adapter(pitch_max_deg=20.0)
    sat, _ = ad.command_frames(0.0, 1.2, view())
    assert sat.body_pitch_rate == pytest.approx(n_yc_to_pitch_rate(1.2, 10.0, 0.0, 0.0), rel=1e-6)
    sat, _ = ad.command_frames(0.02, 1.8, view(pitch=math.radians(21.0)))
    assert sat.body_pitch_rate <= 0.0 and ad.clamped == 1  # beyond the limit: never further nose-up


def test_stall_protection_flies_nose_down_full_thrust_until_the_airspeed_is_back():
    ad = adapter(stall_margin_mps=1.0, px4_stall_hysteresis_mps=1.0)
    sat, _ = ad.command_frames(0.0, 1.5, view(pitch=0.1, airspeed=7.5))
    assert ad.protecting and ad.protections == 1
    assert sat.body_pitch_rate < 0.0 and sat.thrust == pytest.approx(1.0)
    ad.command_frames(0.02, 1.5, view(airspeed=8.5))
    assert ad.protecting  # inside the hysteresis
    ad.command_frames(0.04, 1.5, view(airspeed=9.5))
    assert not ad.protecting and ad.protections == 1
