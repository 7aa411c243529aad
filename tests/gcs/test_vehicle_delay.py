"""The vehicle's own dead time (predictor.vehicle_delay_s, an identified airframe's) in the
station's horizon and reference preview. A command acts that long after it arrives, so the
prediction and the previewed reference must reach uplink + dead time ahead; with the dead time
dropped every simulator test still passed (their airframes have none). Pure Station ticks."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from rps_gcs.config.schema import ControllerConfig, PredictorConfig, ReferenceConfig
from rps_gcs.pilot.reference import Prefilter
from rps_gcs.station import LinkEstimate, Station, Telemetry

UP, DOWN, VD, RATE = 0.25, 0.25, 0.15, 100.0
MEASURED = LinkEstimate(True, 0.3, 0.1, 0.4)  # a measured link unlike the configured one


def station(horizon="known", kind="history", preview="hold") -> Station:
    return Station(ControllerConfig(), PredictorConfig(kind=kind, horizon=horizon, vehicle_delay_s=VD),
                   ReferenceConfig(preview=preview), RATE, UP, DOWN)


def fly(st: Station, n_ticks: int, measured: LinkEstimate | None = None):
    """n_ticks at 100 Hz, a climbing, oscillating sample arriving each tick (measured one
    downlink before); the last tick is returned with the history and the sample it flew from."""
    down = measured.downlink_s if measured is not None else DOWN
    for k in range(n_ticks):
        t = k / RATE
        sample = Telemetry(t - down, t, 0.2 * np.sin(t), 1.0 + 0.4 * np.cos(3 * t))
        st.ingest(sample)
        if k == n_ticks - 1:
            history = copy.deepcopy(st.history)  # the commands the last tick predicted with
        tick = st.tick(t, measured=measured)
    return tick, history, sample


@pytest.mark.parametrize("horizon", ["known", "measured"])
def test_the_horizon_is_age_plus_uplink_plus_the_vehicle_dead_time(horizon):
    """tick.horizon_s = age + uplink + dead time (the uplink configured or measured), and the
    prediction is the station's model integrated across it with each command acting uplink +
    dead time after it was sent."""
    measured = MEASURED if horizon == "measured" else None
    st = station(horizon)
    tick, history, sample = fly(st, 150, measured)
    up = (MEASURED.uplink_s if measured else UP) + VD
    age = tick.t_s - sample.t_meas_s
    assert tick.telemetry_age_s == pytest.approx(age)
    assert tick.horizon_s == pytest.approx(age + up, abs=1e-12)
    A, B = st.model.A, st.model.B
    truth = solve_ivp(lambda t, x: A @ x + B * history.value_at(t - up), (sample.t_meas_s, tick.t_s + up),
                      [sample.theta_rad, sample.n_y_g - 1.0], max_step=1e-3, rtol=1e-10, atol=1e-12).y[:, -1]
    assert max(abs(u) for u in [history.value_at(tick.t_s - k / RATE) for k in range(40)]) > 0.1  # commands flown
    np.testing.assert_allclose([tick.theta_pred_rad, tick.n_y_pred_g], truth, atol=2e-6)


@pytest.mark.parametrize("kind", ["paper", "paper_implicit", "history", "smith", "filtered_smith"])
def test_every_predictor_is_built_over_the_link_plus_the_vehicle_dead_time(kind):
    """make_predictor gets horizon = uplink + downlink + dead time and uplink = uplink + dead
    time: the fixed-horizon forms (paper, paper_implicit) take their Φ, Θ from it."""
    st = station(kind=kind)
    assert st.predictor.horizon_s == pytest.approx(UP + DOWN + VD)
    assert st.predictor.uplink_s == pytest.approx(UP + VD)
    Phi = expm(st.model.A * (UP + DOWN + VD))
    np.testing.assert_allclose(st.predictor.Phi, Phi, atol=1e-12)


def test_the_paper_prediction_is_eq12_across_the_link_plus_the_dead_time():
    """Eq. (12) with τ = uplink + downlink + dead time, and the command that acted when the
    sample was measured: the one sent uplink + dead time before it."""
    st = station(kind="paper")
    tick, history, sample = fly(st, 150)
    tau = UP + DOWN + VD
    M = np.zeros((4, 4))  # Van Loan, as an independent check of Θ
    M[:2, :2], M[:2, 2:] = st.model.A, np.eye(2)
    E = expm(M * tau)
    u = history.value_at(sample.t_meas_s - (UP + VD))
    expected = E[:2, :2] @ [sample.theta_rad, sample.n_y_g - 1.0] + E[:2, 2:] @ st.model.B * u
    assert tick.horizon_s == pytest.approx(tau)
    np.testing.assert_allclose([tick.theta_pred_rad, tick.n_y_pred_g], expected, atol=1e-12)


@pytest.mark.parametrize("horizon", ["known", "measured"])
@pytest.mark.parametrize("preview", ["hold", "now"])
def test_the_preview_reaches_uplink_plus_the_vehicle_dead_time_with_the_stick_held(horizon, preview):
    """preview = "hold": θ_c, θ̇_c are the prefilter propagated across uplink + dead time with
    the stick where it is (Prefilter.preview, and an independent prefilter stepped that far);
    "now": the prefilter's present state. The 0.35 rad step from t = 0, 1.5 s in."""
    measured = MEASURED if horizon == "measured" else None
    st = station(horizon, preview=preview)
    tick, _, _ = fly(st, 150, measured)
    ahead_s = ((MEASURED.uplink_s if measured else UP) + VD) if preview == "hold" else 0.0
    ahead = Prefilter(ReferenceConfig().prefilter, 1.0 / RATE)
    for _ in range(149):
        ahead.step(0.35)
    assert tick.theta_ref_rad == pytest.approx(ahead.x_c, abs=1e-12)
    assert (tick.theta_c_rad, tick.theta_c_dot_radps) == pytest.approx(ahead.preview(0.35, ahead_s), abs=1e-12)
    for _ in range(round(ahead_s * RATE)):  # exact ZOH steps with the stick held = the same propagation
        ahead.step(0.35)
    assert (tick.theta_c_rad, tick.theta_c_dot_radps) == pytest.approx((ahead.x_c, ahead.x_c_dot), abs=1e-12)
