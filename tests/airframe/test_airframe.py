"""Airframe profiles, the gain rule, the airspeed hold and the load-response fit (pure)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rps_gcs.airframe import PAPER, AirframeProfile, derive_settings, load_profile, write_profile
from rps_gcs.config import ConfigError
from rps_gcs.config.gcs import load_gcs_config
from rps_gcs.control.speed_hold import SpeedHold, SpeedHoldParams
from rps_gcs.ident.cli import PATTERN, excitation_g
from rps_gcs.ident.fit import fit_load_response, lag_response, zoh


def test_the_rule_at_the_papers_design_point_gives_the_papers_gains():
    spasm = derive_settings(AirframeProfile("paper", V_trim_mps=246.0, T_bar_s=0.28))["controller"]["spasm"]
    assert spasm["c"] == pytest.approx(15.0) and spasm["eta"] == pytest.approx(5.0)
    assert spasm["epsilon"] == pytest.approx(1.0) and spasm["k_s"] == 0.5
    assert spasm["lambda_min"] == pytest.approx(0.1) and spasm["lambda_max"] == pytest.approx(0.4)
    assert spasm["gamma_adapt"] == pytest.approx(0.2)
    assert PAPER.lags_per_flight_path_time_constant == pytest.approx(5.97, abs=0.01)


def test_the_rule_keeps_the_flight_path_time_constant_in_lags_and_the_reaching_gain():
    prof = AirframeProfile("small", V_trim_mps=22.0, T_bar_s=0.1, vehicle_delay_s=0.25)
    d = derive_settings(prof)
    sp = d["controller"]["spasm"]
    t_gamma = prof.V_trim_mps / (9.80665 * sp["c"])
    assert t_gamma / (prof.T_bar_s + prof.vehicle_delay_s) == pytest.approx(PAPER.lags_per_flight_path_time_constant)
    assert sp["eta"] / sp["epsilon"] == pytest.approx(PAPER.eta / PAPER.epsilon)
    assert sp["lambda_min"] < sp["lambda_initial"] == prof.T_bar_s < sp["lambda_max"]
    assert d["predictor"] == {"V_mps": 22.0, "T_bar_s": 0.1, "vehicle_delay_s": 0.25}


def test_the_rule_at_the_papers_design_point_gives_dsmcs_defaults():
    """DSMC's defaults (c 50, k_i 25, kappa 4 at 246 m/s: both error roots at -1 rad/s) are the
    rule's DSMC at the paper's point; elsewhere the roots move with 1 / (T_bar + dead time)."""
    from rps_gcs.control.dsmc import DsmcParams

    dsmc = derive_settings(AirframeProfile("paper", V_trim_mps=246.0, T_bar_s=0.28))["controller"]["dsmc"]
    d = DsmcParams()
    assert dsmc["c"] == pytest.approx(d.c, rel=0.005) and dsmc["k_i"] == pytest.approx(d.k_i, rel=0.005)
    assert dsmc["kappa"] == pytest.approx(d.kappa)
    small = AirframeProfile("small", V_trim_mps=22.0, T_bar_s=0.1, vehicle_delay_s=0.18)
    ds = derive_settings(small)["controller"]["dsmc"]
    V_g = 22.0 / 9.80665
    roots = np.roots([1.0, ds["c"] / V_g, ds["k_i"] / V_g])  # e'' + (g c / V) e' + (g k_i / V) e = 0
    assert roots == pytest.approx([-PAPER.T_s / 0.28] * 2, rel=1e-4)


def test_the_rule_gives_spasm_an_integral_with_two_equal_roots():
    prof = AirframeProfile("small", V_trim_mps=22.0, T_bar_s=0.1, vehicle_delay_s=0.25)
    sp = derive_settings(prof)["controller"]["spasm"]
    V_g = 22.0 / 9.80665
    roots = np.roots([V_g, sp["c"], sp["c"] * sp["k_i"]])  # (V/g) e'' + c e' + c k_i e = 0
    assert roots[0] == pytest.approx(roots[1], abs=1e-6) and roots[0].real < 0


def test_lqr_with_an_airframe_profile_is_refused_by_name(tmp_path):
    write_profile(tmp_path / "x.toml", AirframeProfile("x", V_trim_mps=30.0, T_bar_s=0.2))
    (tmp_path / "gcs.toml").write_text('[airframe]\nprofile = "x.toml"\n[controller]\nkind = "lqr"\n')
    with pytest.raises(ConfigError, match=r"gcs.toml.*controller.kind.*scales spasm and dsmc, not LQR"):
        load_gcs_config(tmp_path / "gcs.toml")
    cfg = load_gcs_config(tmp_path / "gcs.toml", ["controller.kind=dsmc"])
    assert cfg.controller.dsmc.c == pytest.approx(2 * (0.28 / 0.2) * 30.0 / 9.80665)


def test_profile_round_trip_and_layering_under_overrides(tmp_path):
    prof = AirframeProfile("x", V_trim_mps=30.0, T_bar_s=0.2, vehicle_delay_s=0.1, trim_thrust=0.4)
    write_profile(tmp_path / "x.toml", prof, "made by a test")
    assert load_profile(tmp_path / "x.toml") == prof
    (tmp_path / "gcs.toml").write_text('[airframe]\nprofile = "x.toml"\n[predictor]\nV_mps = 246.0\n')
    cfg = load_gcs_config(tmp_path / "gcs.toml")
    assert cfg.predictor.V_mps == 30.0 and cfg.predictor.vehicle_delay_s == 0.1  # the profile beats the file
    assert cfg.adapter.speed_hold.trim_thrust == 0.4 and cfg.adapter.speed_hold_trim == "config"
    cfg = load_gcs_config(tmp_path / "gcs.toml", ["controller.spasm.c=2.5"])
    assert cfg.controller.spasm.c == 2.5  # --set beats the profile


def test_bad_profiles_name_the_file_and_the_key(tmp_path):
    (tmp_path / "gcs.toml").write_text('[airframe]\nprofile = "nope.toml"\n')
    with pytest.raises(ConfigError, match="airframe.profile: no such profile file"):
        load_gcs_config(tmp_path / "gcs.toml")
    (tmp_path / "bad.toml").write_text('[airframe]\nname = "b"\nV_trim_mps = 22.0\nT_bar_s = -1.0\n')
    with pytest.raises(ConfigError, match=r"bad.toml: airframe.T_bar_s: must lie in"):
        load_profile(tmp_path / "bad.toml")


def test_speed_hold_feeds_the_climb_forward_and_does_not_wind_up():
    h = SpeedHold(SpeedHoldParams(V_trim_mps=22.0, trim_thrust=0.5, k_climb=1.5))
    assert h.update(0.0, 22.0, 0.0) == pytest.approx(0.5)
    assert h.update(0.02, 22.0, 0.08) == pytest.approx(0.5 + 1.5 * math.sin(0.08))
    for k in range(2, 2000):  # 40 s far too slow at full thrust: saturated, the integrator holds
        out = h.update(0.02 * k, 10.0, 0.3)
    assert out == 1.0 and h.integral < 0.05
    assert h.update(40.02, 30.0, 0.0) < 0.5  # and it comes off the limit at once when fast
    assert h.update(40.04, float("nan"), 0.0) == pytest.approx(min(max(0.5 + h.integral, 0.0), 1.0))


def test_excitation_returns_the_pitch_it_takes():
    dt = 0.001
    q_integral = sum(excitation_g(k * dt, 0.15, 2.0) for k in range(int(40 / dt))) * dt
    assert q_integral == pytest.approx(0.0, abs=1e-3)  # each doublet's pitch change sums to zero
    assert max(abs(excitation_g(k * 0.01, 0.15, 2.0)) for k in range(4000)) == 0.15
    assert excitation_g(1.9, 0.15, 2.0) == 0.0 and len(PATTERN) == 12


def test_fit_recovers_a_known_lag_and_dead_time_through_sampling_and_noise():
    rng = np.random.default_rng(3)
    tc = np.arange(0.0, 40.0, 0.02)
    u = np.array([excitation_g(t, 0.15, 4.0) for t in tc])
    tf = np.arange(0.0, 40.0, 0.001)  # the "vehicle", simulated finely
    yf = 0.95 * lag_response(zoh(tc, u, tf - 0.37), 0.001, 0.3) + 0.01
    tm = np.arange(0.0, 40.0, 0.025) + 0.007  # 40 Hz telemetry, its own clock phase
    y = np.interp(tm, tf, yf) + rng.normal(0.0, 0.01, tm.size)
    f = fit_load_response(tc, u, tm, y)
    assert f.T_s == pytest.approx(0.3, rel=0.1) and f.dead_time_s == pytest.approx(0.37, abs=0.015)
    assert f.gain == pytest.approx(0.95, rel=0.03) and f.r2 > 0.9
    assert 0.0 < f.T_std_s < 0.1


def test_fit_refuses_a_flat_command():
    t = np.arange(0.0, 20.0, 0.02)
    with pytest.raises(ValueError, match="does not vary"):
        fit_load_response(t, np.zeros_like(t), t, np.zeros_like(t))


@pytest.mark.parametrize("surface", ["paper", "reference_load"])
def test_reference_load_surface_removes_the_lag_behind_a_moving_reference(surface):
    """A climbing ramp flown through point-mass kinematics (theta_dot = g (n - cos theta) / V, the
    load lagging its command by T, no delay): the paper's surface settles with the error
    (V theta_c_dot / g + cos theta - 1) / c; the reference-load surface with none."""
    from rps_gcs.control.spasm import Spasm, SpasmParams
    from rps_gcs.prediction.linear_model import LinearModel

    V, T, rate, g = 22.0, 0.3, 0.005, 9.80665
    p = SpasmParams(c=1.0, eta=0.3, epsilon=0.07, k_s=0.5, lambda_min=0.1, lambda_max=0.5, lambda_initial=T,
                    gamma_adapt=1e-9, surface=surface)
    ctl = Spasm(p, LinearModel.paper(V, T))
    dt, sub = 0.01, 10
    theta, n = 0.0, 1.0  # total load
    for k in range(1500):  # 15 s: theta_c = 0.075 rad
        t = k * dt
        u = ctl.update(theta, n - 1.0, rate * t, rate, dt).u_g
        for _ in range(sub):
            theta += dt / sub * g * (n - math.cos(theta)) / V
            n += dt / sub * (1.0 + u - n) / T
    err = theta - rate * 15.0
    lag = (V * rate / g + math.cos(theta) - 1.0) / p.c
    if surface == "paper":
        assert err == pytest.approx(-lag, rel=0.1)
    else:
        assert abs(err) < 0.05 * abs(lag)
