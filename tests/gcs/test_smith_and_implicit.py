"""Smith, filtered Smith and the implicit eq. (12) against an exact simulation of the linear model."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from rps_gcs.prediction.factory import make_predictor
from rps_gcs.prediction.history import CommandHistory
from rps_gcs.prediction.implicit import (MAX_ITERATIONS, SOLVED, ImplicitPredictor, fixed_point_next,
                                         fixed_point_start, solve_fixed_point)
from rps_gcs.prediction.linear_model import LinearModel

UP, DOWN, H, T_END = 0.25, 0.25, 0.01, 3.0


def _plant(model, hist):
    """The linear model from rest at t = 0, driven by the commands as the vehicle gets them."""
    f = lambda t, x: model.A @ x + model.B * hist.value_at(t - UP)  # noqa: E731
    return solve_ivp(f, (0.0, T_END + UP), [0.0, 0.0], max_step=H / 2, rtol=1e-10, atol=1e-12, dense_output=True).sol


@pytest.mark.parametrize("kind", ["history", "smith", "filtered_smith"])
def test_predictors_are_exact_on_the_linear_plant(kind):
    """Called every tick as the station does, with telemetry of varying staleness: the prediction
    made at t equals the plant's state at t + uplink."""
    model = LinearModel.paper(246.0, 0.28, 0.1)  # theta0 != 0: A11 != 0 as well
    us = np.random.default_rng(5).uniform(-2.0, 4.0, int(T_END / H))
    full = CommandHistory(keep_s=100.0)
    for k, u in enumerate(us):
        full.record(k * H, float(u))
    truth = _plant(model, full)
    pred = make_predictor(kind, model, UP + DOWN, UP)
    hist = CommandHistory()
    worst = 0.0
    for k, u in enumerate(us):
        now = k * H
        age = DOWN + 0.004 * (k % 3)
        if now - age >= 0.0:
            p = pred.predict(*truth(now - age), age, now, hist)
            if now > 1.0:
                worst = max(worst, float(np.max(np.abs([p.theta_rad, p.n_y_g] - truth(now + UP)))))
        hist.record(now, float(u))
    assert worst < 2e-6  # the ODE solver's tolerance, not the predictor's


def test_smith_passes_a_load_mismatch_unchanged_the_filtered_form_extrapolates_its_ramp():
    """A constant n_y mismatch d (the plant flies d above the model) drives a gamma ramp g/V d
    across the horizon h: Smith leaves it out of the prediction, the filtered form adds it."""
    model = LinearModel.paper(246.0, 0.28)
    d, now = 0.2, 5.0
    hist = CommandHistory()
    smith = make_predictor("smith", model, UP + DOWN, UP)
    filt = make_predictor("filtered_smith", model, UP + DOWN, UP)
    for k in range(int(now / H) + 1):  # model at rest (u = 0); the plant holds n_y = d
        t = k * H
        ps, pf = (pr.predict(0.0, d, DOWN, t, hist) for pr in (smith, filt))
    ramp = model.A[0, 1] * (DOWN + UP) * d
    assert ps.theta_rad == pytest.approx(0.0, abs=1e-12)
    assert pf.theta_rad == pytest.approx(ramp, rel=1e-6)
    assert ps.n_y_g == pytest.approx(d) and pf.n_y_g == pytest.approx(d, rel=1e-6)


def test_implicit_prediction_uses_the_command_being_computed():
    model = LinearModel.paper(246.0, 0.28)
    pr = ImplicitPredictor(model, 0.5, 0.25)
    p0, p1 = pr.at(0.1, 0.5, 0.0), pr.at(0.1, 0.5, 1.0)
    np.testing.assert_allclose([p1.theta_rad - p0.theta_rad, p1.n_y_g - p0.n_y_g], pr.Theta @ model.B)
    np.testing.assert_allclose([p0.theta_rad, p0.n_y_g], pr.Phi @ [0.1, 0.5])


def test_fixed_point_solves_the_limited_equation():
    f = lambda u: 3.0 - 4.0 * u  # noqa: E731  a feedback law: the root of u = 3 - 4u is 0.6
    assert solve_fixed_point(f, -3.0, 7.0) == pytest.approx(0.6, abs=1e-9)
    assert solve_fixed_point(lambda u: 50.0 - u, -3.0, 7.0) == 7.0  # clipped at the limit


def _laws(seed: int, n: int):
    """Feedback laws of the shapes the station's controllers have: a falling gain with a
    saturating (tanh, as SPASM's switching) and a smooth nonlinear part, roots inside the limits,
    at them and beyond them."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        a, k, c, d = rng.normal(0.0, 4.0), rng.uniform(0.05, 20.0), rng.normal(), rng.uniform(0.0, 3.0)
        yield lambda u, a=a, k=k, c=c, d=d: a - k * u + c * math.sin(u) - d * math.tanh(5.0 * u)


def test_the_fixed_point_solve_is_brentq_on_the_limited_equation():
    """solve_fixed_point is written out (so the fast engine compiles it) and must answer as scipy's
    brentq does on g(u) = u - clip(f(u)): the oracle here. Its iterations are brentq's, so the
    answers agree to the last bit; a stated tolerance of 1e-12 is what the test needs."""
    lo, hi, tol = -3.0, 7.0, 1e-10
    inside = 0
    for f in _laws(11, 400):
        g = lambda u, f=f: u - min(max(f(u), lo), hi)  # noqa: E731
        want = lo if g(lo) >= 0 else hi if g(hi) <= 0 else brentq(g, lo, hi, xtol=tol)
        got = solve_fixed_point(f, lo, hi, tol)
        assert got == pytest.approx(want, abs=1e-12)
        assert abs(g(got)) <= 1e-9 or got in (lo, hi)
        inside += lo < want < hi
    assert inside > 300  # most roots lie inside: Brent's iterations, not the end tests, were tried


def test_the_fixed_point_solve_stops_within_its_tolerance_and_its_iteration_bound():
    """A law steep enough that interpolation is poor falls back to bisection and still ends."""
    s = fixed_point_start(-3.0, 7.0, 1e-10)
    calls = 0
    while s.phase != SOLVED:
        s = fixed_point_next(s, 1.0 - 1e6 * (s.u - 0.3) ** 3)
        calls += 1
    assert calls <= MAX_ITERATIONS + 2
    assert s.u == pytest.approx(0.3 + np.cbrt((1.0 - s.u) / 1e6), abs=1e-9)
