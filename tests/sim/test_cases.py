"""The paper's three cases in the lockstep simulation: what we measured, asserted.

Statuses are defined in rps_sim/metrics.py and docs/results.md. Where our
measurement disagrees with the paper, the test asserts the measurement and says why.
"""

import json
import math

import pytest

from rps_sim.config import load_sim_config
from rps_sim.lockstep import run
from rps_sim.metrics import compute

TUNED = ["controller.spasm.epsilon=1.0"]  # our station default: a 10x wider boundary layer


def metrics(configs_dir, name, sets=()):
    return compute(run(load_sim_config(configs_dir / name, list(sets))))


def test_case1_lqr_settles(configs_dir):
    m = metrics(configs_dir, "case1.toml", ["controller.kind=lqr"])
    assert m["status"] == "settled"
    assert m["final_abs_error_rad"] < 0.01


def test_case1_spasm_with_paper_gains_limit_cycles_in_n_yc(configs_dir):
    # Disagrees with the paper's Fig. 3. The boundary-layer gain eta/epsilon = 50 closes a
    # loop on the measured n_y around a CAS that is not first order above a few rad/s:
    # theta tracks, but n_yc chatters between the limits (docs/results.md).
    m = metrics(configs_dir, "case1.toml")
    assert m["status"] == "limit_cycle"
    assert m["n_yc_peak_to_peak_last_5s_g"] > 2.0
    assert m["final_abs_error_rad"] < 0.03


def test_case1_spasm_with_wider_boundary_layer_settles(configs_dir):
    m = metrics(configs_dir, "case1.toml", TUNED)
    assert m["status"] == "settled"
    assert m["final_abs_error_rad"] < 0.01


def test_case2_spasm_history_settles_with_bounded_command(configs_dir):
    m = metrics(configs_dir, "case2.toml")
    assert m["status"] == "settled"
    assert m["final_abs_error_rad"] < 0.01
    assert m["n_yc_max_abs_g"] < 8.0
    assert m["n_yc_peak_to_peak_last_5s_g"] < 0.5


def test_case2_command_peak_is_the_first_tick_answering_the_step_previewed_over_the_uplink(configs_dir):
    """Fig. 8's 5.25 g at t = 0 (docs/results.md, Figures): not a start-up defect. With preview
    "hold" the station aims at the prefiltered step one uplink ahead, theta_c(0) = A (1 - (1 +
    w tau) e^(-w tau)) for the critically damped prefilter; the vehicle is at rest (theta_hat =
    n_y_hat = 0, lambda_hat = 0), so s(0) = -c theta_c(0) and eq. (29) commands eta tanh(-s/eps) -
    k_s s, the peak of the run. With preview "now" the same first tick commands nothing."""
    cfg = load_sim_config(configs_dir / "case2.toml", ["sim.duration_s=1"])
    f, p = cfg.file, cfg.file.controller.spasm
    w, tau, amp = f.reference.prefilter.omega_n_radps, f.link.uplink_delay_s, f.reference.profile.amplitude_rad
    assert (f.reference.preview, f.reference.prefilter.zeta, f.reference.profile.start_s) == ("hold", 1.0, 0.0)
    r = run(cfg)
    first = r.ticks[0]
    theta_c0 = amp * (1 - (1 + w * tau) * math.exp(-w * tau))
    assert first.theta_c_rad == pytest.approx(theta_c0, rel=1e-9)
    assert (first.theta_pred_rad, first.n_y_pred_g, first.lambda_hat) == pytest.approx((0, 0, 0), abs=1e-12)
    s0 = -p.c * theta_c0
    assert first.s == pytest.approx(s0, rel=1e-9)  # over a boundary layer away
    assert first.u_g == pytest.approx(p.eta * math.tanh(-s0 / p.epsilon) - p.k_s * s0, rel=1e-9)
    u = r.array("u_g")
    assert int(u.argmax()) == 0 and u[3] < first.u_g / 4  # a one-tick spike
    now = run(load_sim_config(configs_dir / "case2.toml", ["sim.duration_s=1", "reference.preview=now"]))
    before_echo = now.array("t_s") < f.link.uplink_delay_s + f.link.downlink_delay_s  # before the first command's echo
    assert now.ticks[0].u_g == pytest.approx(0.0, abs=1e-12) and now.array("u_g")[before_echo].max() < first.u_g / 4


def test_case2_spasm_paper_predictor_does_not_converge(configs_dir):
    # Eq. (12) read literally predicts with the command of a full delay ago, so the predicted
    # state does not respond to the command being computed: the loop does not converge.
    m = metrics(configs_dir, "case2.toml", ["predictor.kind=paper"])
    assert m["status"] in ("diverged", "limit_cycle")
    assert m["final_abs_error_rad"] > 0.05


def test_case2_lqr_without_predictor_settles_at_half_a_second(configs_dir):
    # Disagrees with the paper's Fig. 4 for our weights (docs/results.md gives its margin).
    m = metrics(configs_dir, "case2.toml", ["controller.kind=lqr", "predictor.kind=none"])
    assert m["status"] == "settled"


@pytest.mark.parametrize("case", ["case3_short.toml", "case3_long.toml"])
def test_case3_spasm_history_settles_with_mismatched_horizon(configs_dir, case):
    m = metrics(configs_dir, case)
    assert m["predictor_horizon_s"] == pytest.approx(0.3, abs=0.02)
    assert m["status"] == "settled"
    assert m["final_abs_error_rad"] < 0.01


def test_same_seed_gives_identical_metrics(configs_dir):
    sets = ["uncertainty.mode=random", "sim.duration_s=6"]
    a = metrics(configs_dir, "case2.toml", sets + ["sim.seed=7"])
    b = metrics(configs_dir, "case2.toml", sets + ["sim.seed=7"])
    c = metrics(configs_dir, "case2.toml", sets + ["sim.seed=8"])
    for m in (a, b, c):
        m.pop("sim_wall_s")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert a["uncertainty"] != c["uncertainty"]
