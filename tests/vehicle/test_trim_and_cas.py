"""The vehicle core: trim holds, the CAS is a stable near-first-order lag, the model is deterministic."""

import math

import numpy as np
import pytest

from rps_vehicle_emu.config import load_airframe
from rps_vehicle_emu.vehicle.identify import cas_step_fit
from rps_vehicle_emu.vehicle.model import ResolvedUncertainty
from rps_vehicle_emu.vehicle.params import Disturbance, Uncertainty
from rps_vehicle_emu.vehicle.trim import trim
from rps_vehicle_emu.vehicle.vehicle import Vehicle


@pytest.fixture(scope="module")
def airframe(configs_dir):
    return load_airframe(configs_dir / "vehicle.toml")


def test_trim_is_an_equilibrium_at_8000m_246mps(airframe):
    unc = ResolvedUncertainty.none()
    tr = trim(airframe.params, unc, 246.0, 8000.0)
    assert 0.0 < tr.alpha_rad < 0.1
    assert abs(tr.elevator_rad) < 0.1
    veh = Vehicle(airframe.params, unc, tr, 1000)
    veh.command(tr.n_y_g)
    veh.advance(20_000)  # 20 s, no command change
    s = veh.sample()
    # bounds: 0.5 m altitude, 0.01 m/s speed, 1e-4 rad flight-path angle over 20 s
    assert abs(s.H_m - 8000.0) < 0.5
    assert abs(s.V_mps - 246.0) < 0.01
    assert abs(s.gamma_rad) < 1e-4
    assert abs(s.n_y_g - 1.0) < 1e-4
    assert 0.79 < s.mach < 0.81


def test_trim_holds_with_case_ii_uncertainties_and_speed_hold(airframe):
    u = Uncertainty(enabled=True, delta_drag=0.1, delta_lift=-0.1, delta_moment=0.3,
                    d_v_mps2=Disturbance(0.06, 0.5), d_alpha_radps=Disturbance(0.05, 0.2),
                    d_gamma_radps=Disturbance(0.005, 0.3), d_q_radps2=Disturbance(0.001, 0.6),
                    d_ny_g=Disturbance(0.003, 0.7))
    unc = ResolvedUncertainty.resolve(u, np.random.default_rng(0))
    tr = trim(airframe.params, unc, 246.0, 8000.0)
    veh = Vehicle(airframe.params, unc, tr, 1000)
    veh.command(tr.n_y_g)
    worst = 0.0
    for _ in range(200):
        veh.advance(100)
        s = veh.sample()
        worst = max(worst, abs(s.V_mps - 246.0))
    # the disturbances move it; the CAS and the speed hold keep it near the trim
    assert worst < 2.0
    assert abs(s.gamma_rad) < 0.05
    assert abs(s.H_m - 8000.0) < 150.0


def test_cas_step_fits_a_first_order_lag_near_the_papers_T(airframe):
    fit = cas_step_fit(airframe.params, ResolvedUncertainty.none(), 246.0, 8000.0)
    print(f"\nCAS first-order fit: T = {fit.T_s:.3f} s (paper: 0.28 s), gain {fit.gain:.3f}, "
          f"rms residual {fit.rms_residual_g / fit.step_g:.1%} of the step, t63 = {fit.t63_s:.3f} s, "
          f"overshoot {fit.overshoot_g / fit.step_g:.1%}")
    assert 0.24 < fit.T_s < 0.32
    assert fit.gain == pytest.approx(1.0, abs=0.05)  # integral action: no steady-state error
    assert fit.rms_residual_g / fit.step_g < 0.10
    assert fit.overshoot_g / fit.step_g < 0.10


def test_nonfinite_command_is_refused(airframe):
    unc = ResolvedUncertainty.none()
    veh = Vehicle(airframe.params, unc, trim(airframe.params, unc, 246.0, 8000.0), 1000)
    with pytest.raises(ValueError):
        veh.command(math.nan)


def test_plant_rate_below_500hz_is_refused(airframe):
    unc = ResolvedUncertainty.none()
    with pytest.raises(ValueError, match="plant_rate_hz"):
        Vehicle(airframe.params, unc, trim(airframe.params, unc, 246.0, 8000.0), 200)
