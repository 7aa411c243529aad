"""Closed-loop checks from issue 14, in the lockstep simulation: prediction exactness, λ̂ → T,
the Fig. 4 LQR, and the DSMC controller's Case II numbers (asserted as measured; tolerances
say how far they may move). Numbers and commands: docs/results.md."""

import numpy as np
import pytest

from rps_gcs.constants import G_MPS2
from rps_sim.config import load_sim_config
from rps_sim.lockstep import run
from rps_sim.margin import status_at
from rps_sim.metrics import compute

FIRST_ORDER = ["vehicle.model=first_order", "controller.spasm.epsilon=1.0"]


def sim(configs_dir, name, sets=()):
    r = run(load_sim_config(configs_dir / name, list(sets)))
    return r, compute(r)


@pytest.mark.parametrize("kind", ["history", "smith", "filtered_smith"])
@pytest.mark.parametrize("up, down", [(0.25, 0.25), (0.1, 0.4)])
def test_prediction_made_at_t_is_the_state_at_t_plus_uplink(configs_dir, kind, up, down):
    """On the first-order plant (the station's model but for γ' = g/V (n_y − cos γ)), telemetry at
    100 Hz and the station at 200 Hz (every other sample 5 ms stale): n_y is predicted to
    rounding, γ within the cos γ term the model leaves out, (g/V)(1 − cos γ) over the horizon."""
    amp = 0.02
    r, _ = sim(configs_dir, "case1.toml", FIRST_ORDER + [
        f"link.uplink_delay_s={up}", f"link.downlink_delay_s={down}", f"predictor.kind={kind}",
        f"reference.profile.amplitude_rad={amp}", "sim.duration_s=8"])
    k = round(up * r.config.file.station.control_rate_hz)
    n_err = np.abs(r.array("n_y_pred_g")[:-k] - (r.truth_array("n_y_g")[k:] - 1.0))
    th_err = np.abs(r.array("theta_pred_rad")[:-k] - r.truth_array("gamma_rad")[k:])
    cos_term = G_MPS2 / 246.0 * (1.0 - np.cos(1.2 * amp)) * (up + down)
    assert n_err.max() < 1e-9
    assert th_err.max() < (1.6 if kind == "filtered_smith" else 1.1) * cos_term


@pytest.mark.parametrize("T_s", [0.2, 0.3])
def test_lambda_hat_identifies_the_lag_on_a_doublet_without_delay(configs_dir, T_s):
    """λ̂ only moves with s ≠ 0; on a doublet with γ = 2 (ten times the paper's) it reaches T.
    Measured: 0.2048 (T = 0.2), 0.2993 (T = 0.3)."""
    _, m = sim(configs_dir, "case1.toml", FIRST_ORDER + [
        f"vehicle.first_order_T_s={T_s}", "reference.profile.kind=doublet", "controller.spasm.gamma_adapt=2.0"])
    assert m["lambda_hat_final"] == pytest.approx(T_s, abs=0.01)


def test_the_fig4_lqr_tracks_case1_and_limit_cycles_at_half_a_second(configs_dir):
    stiff = ["controller.kind=lqr", "predictor.kind=none", "controller.lqr.q_theta=6000",
             "controller.lqr.q_integral=800"]
    _, m1 = sim(configs_dir, "case1.toml", stiff)
    _, m2 = sim(configs_dir, "case2.toml", stiff)
    assert m1["status"] == "settled" and m1["iae_theta_rad_s"] == pytest.approx(0.0194, abs=0.002)
    assert m2["status"] == "limit_cycle" and m2["n_yc_peak_to_peak_last_5s_g"] > 8.0  # measured 9.24 g


def test_dsmc_beats_spasm_and_lqr_with_history_by_20_percent_in_case2(configs_dir):
    _, dsmc = sim(configs_dir, "case2.toml", ["controller.kind=dsmc"])
    _, spasm = sim(configs_dir, "case2.toml")
    _, lqr = sim(configs_dir, "case2.toml", ["controller.kind=lqr"])
    assert dsmc["status"] == "settled"
    assert dsmc["iae_theta_rad_s"] == pytest.approx(0.0763, abs=0.005)  # measured 0.0763
    assert dsmc["iae_theta_rad_s"] <= 0.8 * min(spasm["iae_theta_rad_s"], lqr["iae_theta_rad_s"])
    assert dsmc["n_yc_max_abs_g"] < 6.0  # measured 5.33 g, within the same [-2, 8] g limits
    assert dsmc["n_yc_peak_to_peak_last_5s_g"] < 0.2  # measured 0.095 g


def test_against_the_stiff_lqr_dsmc_leads_with_hold_and_ties_with_now(configs_dir):
    """README and docs/results.md: the -71 % is against the soft default LQR; the Fig. 4 LQR
    (q_theta 6000, q_integral 800) + history is 10 % behind with "hold" and level with "now"."""
    stiff = ["controller.kind=lqr", "controller.lqr.q_theta=6000", "controller.lqr.q_integral=800"]
    _, lqr_hold = sim(configs_dir, "case2.toml", stiff)
    _, lqr_now = sim(configs_dir, "case2.toml", stiff + ["reference.preview=now"])
    _, dsmc_now = sim(configs_dir, "case2.toml", ["controller.kind=dsmc", "reference.preview=now"])
    assert lqr_hold["status"] == lqr_now["status"] == dsmc_now["status"] == "settled"
    assert lqr_hold["iae_theta_rad_s"] == pytest.approx(0.0849, abs=0.003)
    assert dsmc_now["iae_theta_rad_s"] == pytest.approx(0.0960, abs=0.003)
    assert abs(lqr_now["iae_theta_rad_s"] - dsmc_now["iae_theta_rad_s"]) < 0.005


def test_dsmc_does_not_chatter_at_50_hz(configs_dir):
    _, m = sim(configs_dir, "case2.toml", ["controller.kind=dsmc", "station.control_rate_hz=50"])
    assert m["status"] == "settled" and m["iae_theta_rad_s"] == pytest.approx(0.0761, abs=0.005)


def test_dsmc_is_stable_at_5_s_of_delay_with_the_case2_uncertainties(configs_dir):
    """The margin's far end (rps-sim margin --criterion stable, 60 s runs; the whole scan is in
    docs/results.md): 2.5 s up + 2.5 s down, the predictor told the truth."""
    st = status_at(str(configs_dir / "case2.toml"), ["controller.kind=dsmc", "sim.duration_s=60"], 5.0, 0.5,
                   True, "stable")
    assert st == "settled"
