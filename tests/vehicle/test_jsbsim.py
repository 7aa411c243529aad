"""JSBSim's F-16 as the plant (docs/jsbsim.md): trim, the CAS's step response, the Deltas and d_i,
and the paper's Case II in lockstep. The bounds are the measured values with the margins stated."""

import math

import pytest

from rps_sim.config import load_sim_config
from rps_sim.lockstep import run
from rps_sim.metrics import compute
from rps_vehicle_emu.vehicle.identify import step_fit
from rps_vehicle_emu.vehicle.model import ResolvedUncertainty
from rps_vehicle_emu.vehicle.params import JsbsimPlant
from rps_vehicle_emu.vehicle.trim import TrimError

jsbsim = pytest.importorskip("jsbsim")
from rps_vehicle_emu.vehicle.jsbsim_vehicle import JsbsimVehicle  # noqa: E402

# What "trimmed" means here: JSBSim's residual body accelerations after FGTrim
TRIM_ACCEL_MPS2 = 1e-3
TRIM_QDOT_RADPS2 = 1e-6
# The CAS's step on the F-16 (paper's gains, 4 s window): fitted T = 0.480 s measured; the band is +-15 %
CAS_T_BAND_S = (0.41, 0.56)


def f16(**kw) -> JsbsimVehicle:
    return JsbsimVehicle(JsbsimPlant(**kw), ResolvedUncertainty.none(), 1000)


def test_the_f16_trims_at_the_papers_point_and_stays_there():
    v = f16()
    tr = v.trim
    udot, wdot, qdot = tr.residuals
    assert abs(udot) < TRIM_ACCEL_MPS2 and abs(wdot) < TRIM_ACCEL_MPS2 and abs(qdot) < TRIM_QDOT_RADPS2
    assert tr.V_mps == pytest.approx(246.0, abs=1e-6)
    assert 0.0 < tr.alpha_rad < 0.1 and abs(tr.elevator_rad) < 0.1
    n0 = v.sample().n_y_g
    assert n0 == pytest.approx(1.0, abs=0.01)  # load relative to local gravity on a round, rotating Earth
    v.advance(round(10.0 / v.dt_s))  # 10 s, the trim command held
    s = v.sample()
    assert s.t_s == pytest.approx(10.0)
    assert abs(s.gamma_rad) < 2e-3 and abs(s.n_y_g - n0) < 2e-3 and abs(s.V_mps - 246.0) < 0.5


def test_the_cas_step_on_the_f16_is_first_order_like_with_the_documented_T():
    fit = step_fit(f16(), step_g=0.5, duration_s=4.0)
    assert CAS_T_BAND_S[0] < fit.T_s < CAS_T_BAND_S[1], fit
    assert fit.gain == pytest.approx(1.0, abs=0.05)  # the CAS integrates the error away
    assert fit.rms_residual_g / fit.step_g < 0.2 and fit.overshoot_g / fit.step_g < 0.3


def test_the_deltas_act_on_jsbsims_forces():
    nominal = f16().trim
    lift = JsbsimVehicle(JsbsimPlant(), ResolvedUncertainty(True, ((0.0, 0.0),) * 5, 0.0, -0.1, 0.0), 1000).trim
    drag = JsbsimVehicle(JsbsimPlant(), ResolvedUncertainty(True, ((0.0, 0.0),) * 5, 0.1, 0.0, 0.0), 1000).trim
    assert lift.alpha_rad > 1.1 * nominal.alpha_rad  # 10 % less lift: more alpha for 1 g
    assert drag.throttle_norm > nominal.throttle_norm  # 10 % more drag: more throttle


def test_a_pitch_disturbance_moves_q_as_d_q_says():
    # d_q = 0.05 sin(pi/2 t) rad/s^2 with the CAS and autothrottle off: after 0.1 s the pitch rate
    # differs by ~ the integral, 3.9e-4 rad/s, less the aircraft's own damping
    plain = dict(speed_hold={"enabled": False}, cas={"k_ny": 0.0, "k_alpha": 1e-9, "k_q": -1e-9})
    d = [(0.0, 0.0)] * 5
    d[3] = (0.05, math.pi / 2)
    base = JsbsimVehicle(JsbsimPlant(**plain), ResolvedUncertainty.none(), 1000)
    hit = JsbsimVehicle(JsbsimPlant(**plain), ResolvedUncertainty(True, tuple(d), 0.0, 0.0, 0.0), 1000)
    base.advance(100)
    hit.advance(100)
    dq = hit.sample().q_radps - base.sample().q_radps
    assert 2.0e-4 < dq < 4.0e-4


def test_an_unknown_aircraft_and_an_untrimmable_point_are_refused():
    with pytest.raises(ValueError, match="no JSBSim aircraft"):
        f16(aircraft="no_such_plane")
    with pytest.raises(TrimError):
        f16(initial={"V_mps": 60.0, "H_m": 15000.0})


def test_case2_spasm_history_settles_on_the_jsbsim_f16(configs_dir):
    # measured: settled, IAE 0.597 rad s, final |e| 0.0070 rad, n_yc p-p (last 5 s) 0.054 g
    m = compute(run(load_sim_config(configs_dir / "jsbsim_f16_case2.toml")))
    assert m["status"] == "settled"
    assert m["final_abs_error_rad"] < 0.01
    assert m["n_yc_peak_to_peak_last_5s_g"] < 0.1
    assert m["iae_theta_rad_s"] == pytest.approx(0.597, abs=0.05)
