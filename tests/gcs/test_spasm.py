"""The SPASM law (29) and the projection (39)-(40)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rps_gcs.control.spasm import Spasm, SpasmParams, project, tanh
from rps_gcs.prediction.linear_model import LinearModel

MODEL = LinearModel.paper(246.0, 0.28, 0.05)


def test_control_law_matches_eq_29_by_hand():
    p = SpasmParams(lambda_initial=0.25)
    c = Spasm(p, MODEL)
    th, ny, thc, thc_dot = 0.1, 0.5, 0.12, 0.05
    out = c.update(th, ny, thc, thc_dot, 0.01)
    A11, A12 = MODEL.A[0, 0], MODEL.A[0, 1]
    s = p.c * (th - thc) + ny
    u = (-0.25 * p.c * A11 * th - 0.25 * p.c * A12 * ny + ny + 0.25 * p.c * thc_dot
         - p.eta * math.tanh(s / p.epsilon) - p.k_s * s)
    assert out.s == pytest.approx(s)
    assert out.u_g == pytest.approx(u)


def test_projection_stops_outward_motion_only():
    assert project(0.4, +1.0, 0.1, 0.4) == 0.0
    assert project(0.4, -1.0, 0.1, 0.4) == -1.0
    assert project(0.1, -1.0, 0.1, 0.4) == 0.0
    assert project(0.1, +1.0, 0.1, 0.4) == 1.0
    assert project(0.0, +0.3, 0.1, 0.4) == 0.3  # the paper's zero start may rise into the set


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-1, 1), st.floats(-5, 5), st.floats(-1, 1), st.floats(-1, 1)),
                min_size=1, max_size=300),
       st.floats(0.1, 0.4))
def test_lambda_hat_never_leaves_bounds_once_inside(inputs, lam0):
    p = SpasmParams(lambda_initial=lam0, gamma_adapt=50.0)  # aggressive adaptation, worst case
    c = Spasm(p, MODEL)
    for th, ny, thc, thc_dot in inputs:
        c.update(th, ny, thc, thc_dot, 0.02)
        assert p.lambda_min <= c.lambda_hat <= p.lambda_max


def test_lambda_hat_from_zero_enters_and_stays():
    p = SpasmParams(lambda_initial=0.0, gamma_adapt=5.0)
    c = Spasm(p, MODEL)
    seen_inside = False
    rng = np.random.default_rng(0)
    for _ in range(5000):
        # s < 0 with xi > 0 drives lambda_hat up (rate = -gamma*s*c*xi > 0 needs s*xi < 0)
        c.update(0.0, -0.05, 0.01 * rng.random(), 0.5, 0.01)
        if p.lambda_min <= c.lambda_hat:
            seen_inside = True
        if seen_inside:
            assert p.lambda_min <= c.lambda_hat <= p.lambda_max
    assert seen_inside


def test_invalid_params_are_rejected():
    """Built in code, not only from a file: the bounds hold at construction."""
    with pytest.raises(ValueError, match="lambda_max"):
        SpasmParams(lambda_min=0.5, lambda_max=0.4)
    with pytest.raises(ValueError, match="epsilon"):
        SpasmParams(epsilon=0.0)


def test_the_laws_tanh_is_libms_to_round_off():
    """spasm.tanh (one exp; both engines run it) against math.tanh: within 2 ulp of 1 everywhere,
    exactly +-1 where tanh rounds to it, NaN for NaN."""
    x = np.concatenate([np.linspace(-25.0, 25.0, 20001), np.geomspace(1e-300, 30.0, 2000),
                        -np.geomspace(1e-300, 30.0, 2000), [0.0, -0.0, np.inf, -np.inf, 19.5, -19.5]])
    err = np.array([abs(tanh(float(v)) - math.tanh(float(v))) for v in x])
    assert err.max() <= 4.5e-16
    assert tanh(21.0) == 1.0 == tanh(math.inf) and tanh(-21.0) == -1.0
    assert math.isnan(tanh(math.nan))
