"""The stability judge: the linearised sampled closed loop against the linear delay margin of a
known loop and against long nonlinear runs; margins at the grid's end are lower bounds."""

import numpy as np
import pytest

from rps_gcs.control.linear_margin import delay_margin_s
from rps_gcs.control.lqr import Lqr, LqrParams
from rps_gcs.prediction.linear_model import LinearModel
from rps_sim import cli
from rps_sim.config import load_sim_config
from rps_sim.margin import delay_margin
from rps_sim.stability import LONG_RUN_SETS, judge, linear_verdict

CASE2 = "configs/case2.toml"
# LQR + no predictor on the paper's own first-order plant (T = 0.28 s, the station's model):
# a loop whose continuous-time delay margin linear_margin computes exactly
FIRST_ORDER_LQR = ["controller.kind=lqr", "predictor.kind=none", "vehicle.model=first_order"]


def _at(total_s, *extra):
    d = total_s / 2
    return load_sim_config(CASE2, FIRST_ORDER_LQR + [f"link.uplink_delay_s={d}", f"link.downlink_delay_s={d}",
                                                     *extra])


def _continuous_margin_s() -> float:
    model = LinearModel.paper(246.0, 0.28)
    A, B = model.A, model.B
    Aa = np.array([[A[0, 0], A[0, 1], 0.0], [A[1, 0], A[1, 1], 0.0], [1.0, 0.0, 0.0]])
    return delay_margin_s(Aa, np.array([B[0], B[1], 0.0]), Lqr(LqrParams(), model).K)


def test_spectral_radius_crosses_one_at_the_linear_delay_margin():
    tau = _continuous_margin_s()
    assert tau == pytest.approx(2.35, abs=0.01)
    below, above = linear_verdict(_at(tau - 0.05)), linear_verdict(_at(tau + 0.05))
    assert below.status == "stable" and below.rho_per_tick < 1.0
    assert above.status == "unstable" and above.rho_per_tick > 1.0


def test_linear_judgement_agrees_with_long_nonlinear_runs_either_side():
    long = ["sim.duration_s=60", *LONG_RUN_SETS]
    status, details = judge(_at(2.0), _at(2.0, *long))
    assert status == "stable" and details["long"]["status"] == "stable"
    status, details = judge(_at(2.7), _at(2.7, *long))
    assert status == "unstable" and details["linear"]["sigma_per_s"] > 0.02
    assert details["long"]["status"] != "stable"  # grows into the command limits and stays there
    assert max(details["long"]["n_yc_p2p_g"]) > 5.0


def test_a_margin_at_the_grids_end_is_a_lower_bound(capsys):
    r = delay_margin(CASE2, FIRST_ORDER_LQR, max_s=1.0, step_s=0.5, criterion="linear")
    assert r.at_grid_end and r.margin_s == 1.0 and r.label == "≥ 1.00 s"
    assert cli.main(["margin", CASE2, *sum((["--set", s] for s in FIRST_ORDER_LQR), []), "--max-delay", "0.5",
                     "--step", "0.5", "--criterion", "linear"]) == 0
    assert "delay margin (criterion linear: the linearised sampled loop): ≥ 0.50 s" in capsys.readouterr().out


def test_an_unknown_criterion_is_refused():
    with pytest.raises(ValueError, match="criterion"):
        delay_margin(CASE2, FIRST_ORDER_LQR, criterion="window")


def test_a_loop_unstable_at_small_delays_is_reported_from_where_it_becomes_stable():
    from rps_sim.margin import _first_crossing

    r = _first_crossing(lambda d: "stable" if 0.3 <= d < 1.3 else "unstable", [0.0, 0.5, 1.0, 1.5, 2.0], 0.01)
    assert r.stable_from_s == 0.5 and r.margin_s == pytest.approx(1.3, abs=0.01) and not r.at_grid_end
    assert r.first_failure_status == "unstable" and r.label.endswith("stable from 0.50 s")
