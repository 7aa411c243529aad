"""The predictor forms against an exact simulation of the station's own linear model."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rps_gcs.prediction.history import CommandHistory
from rps_gcs.prediction.linear_model import LinearModel
from rps_gcs.prediction.predictor import Predictor

UP, DOWN, H = 0.25, 0.25, 0.01  # link delays, control period


def _commands(rng, n):
    return rng.uniform(-2.0, 4.0, n)


def _truth(model, hist, x0, t0, t1):
    """The linear model integrated with the commands acting on the vehicle (sent UP earlier)."""
    f = lambda t, x: model.A @ x + model.B * hist.value_at(t - UP)  # noqa: E731
    sol = solve_ivp(f, (t0, t1), x0, max_step=H / 20, rtol=1e-10, atol=1e-12)
    return sol.y[:, -1]


@pytest.mark.parametrize("staleness", [0.0, 0.004, 0.0137])
def test_history_predictor_is_exact_on_its_own_model(staleness):
    model = LinearModel.paper(246.0, 0.28, 0.1)
    rng = np.random.default_rng(3)
    hist = CommandHistory()
    now = 2.0
    for k, u in enumerate(_commands(rng, int(now / H))):
        hist.record(k * H, float(u))
    age = DOWN + staleness
    t_meas = now - age
    x_meas = np.array([0.12, 0.8])
    pred = Predictor("history", model, UP + DOWN, UP).predict(*x_meas, age, now, hist)
    truth = _truth(model, hist, x_meas, t_meas, now + UP)
    np.testing.assert_allclose([pred.theta_rad, pred.n_y_g], truth, atol=2e-6)
    assert pred.horizon_s == pytest.approx(age + UP)


def test_paper_predictor_uses_the_command_acting_at_measurement_time():
    model = LinearModel.paper(246.0, 0.28)
    p = Predictor("paper", model, 0.5, 0.25)
    hist = CommandHistory()
    hist.record(0.0, 1.0)  # acting when the sample was measured (sent 0.25 s before it)
    hist.record(0.6, 3.0)  # sent after: the literal eq. (12) ignores it
    now, age = 1.0, 0.25
    pred = p.predict(0.1, 0.2, age, now, hist)
    expected = p.Phi @ [0.1, 0.2] + p.Theta @ model.B * 1.0
    np.testing.assert_allclose([pred.theta_rad, pred.n_y_g], expected, atol=1e-12)


def test_none_predictor_returns_the_delayed_sample():
    p = Predictor("none", LinearModel.paper(246.0, 0.28), 0.5, 0.25)
    pred = p.predict(0.3, -0.1, 0.25, 5.0, CommandHistory())
    assert (pred.theta_rad, pred.n_y_g, pred.horizon_s) == (0.3, -0.1, 0.0)


def test_history_is_pruned_but_keeps_the_window():
    hist = CommandHistory(keep_s=1.0)
    for k in range(10_000):
        hist.record(k * 0.01, float(k))
    assert hist.kept < 300 and hist.capacity <= 512  # bounded memory over a long session
    assert hist.value_at(99.985) == 9998.0
    segs = hist.segments(99.5, 99.99)
    assert sum(d for d, _ in segs) == pytest.approx(0.49)


def test_history_rejects_out_of_order_records():
    hist = CommandHistory()
    hist.record(1.0, 0.0)
    with pytest.raises(ValueError):
        hist.record(0.5, 0.0)


def test_command_history_prunes_and_compacts_without_changing_an_answer():
    """Against the unpruned list and bisect: every query within keep_s of the newest command, over
    a session long enough to prune many times and to compact and grow the arrays."""
    import bisect

    rng = np.random.default_rng(7)
    hist = CommandHistory(0.25, keep_s=0.5, capacity=8)
    ts, us = [float("-inf")], [0.25]
    for k in range(3000):
        t = k * 0.02 + float(rng.uniform(0.0, 0.004))
        u = float(rng.normal())
        hist.record(t, u)
        ts.append(t)
        us.append(u)
        for q in (t - 0.49, t - 0.2, t, t + 1.0):
            assert hist.value_at(q) == us[bisect.bisect_right(ts, q) - 1]
        t0 = t - 0.45
        i = bisect.bisect_right(ts, t0) - 1
        want, at = [], t0
        while at < t + 0.1:
            end = min(ts[i + 1] if i + 1 < len(ts) else math.inf, t + 0.1)
            if end > at:
                want.append((end - at, us[i]))
            at, i = end, i + 1
        assert hist.segments(t0, t + 0.1) == want
    assert hist.first_record_s > 3000 * 0.02 - 0.5 - 64 * 0.024  # pruned (amortised: up to 64 extra)
    assert hist.capacity <= 256  # compacted, not grown with the session
    with pytest.raises(ValueError, match="time order"):
        hist.record(t - 1.0, 0.0)
