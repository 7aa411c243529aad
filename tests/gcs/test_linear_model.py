"""Phi and Theta: the paper's printed values, and the closed form where it exists."""

import numpy as np
import pytest

from rps_gcs.prediction.linear_model import LinearModel, transition

# Section IV prints these for g = 9.81, V = 246 m/s, T = 0.28 s, theta0 = 0.
PAPER = {
    0.5: ([[1, 0.009], [0, 0.168]], [[0.5, 0.003], [0, 0.233]]),
    0.3: ([[1, 0.007], [0, 0.343]], [[0.3, 0.001], [0, 0.184]]),
}


@pytest.mark.parametrize("tau", sorted(PAPER))
def test_phi_theta_match_the_paper_to_three_decimals(tau):
    m = LinearModel.paper(V_mps=246.0, T_s=0.28, theta0_rad=0.0, g_mps2=9.81)
    Phi, Theta = transition(m.A, tau)
    phi_paper, theta_paper = PAPER[tau]
    np.testing.assert_allclose(np.round(Phi, 3), phi_paper, atol=1e-12)
    np.testing.assert_allclose(np.round(Theta, 3), theta_paper, atol=1e-12)


def test_singular_A_is_handled():
    m = LinearModel.paper(246.0, 0.28, 0.0)
    assert abs(np.linalg.det(m.A)) < 1e-12  # A11 = g sin(0)/V = 0 and A21 = 0: singular
    Phi, Theta = transition(m.A, 0.5)
    assert np.all(np.isfinite(Theta))


@pytest.mark.parametrize("theta0", [0.2, -0.35, 0.6])
def test_agrees_with_closed_form_for_nonsingular_A(theta0):
    m = LinearModel.paper(246.0, 0.28, theta0)
    Phi, Theta = transition(m.A, 0.5)
    closed = np.linalg.solve(m.A, Phi - np.eye(2))  # eq. (10): A^-1 (e^{A tau} - I)
    np.testing.assert_allclose(Theta, closed, rtol=1e-9, atol=1e-12)


def test_zero_horizon_is_identity_and_zero():
    m = LinearModel.paper(246.0, 0.28)
    Phi, Theta = transition(m.A, 0.0)
    np.testing.assert_allclose(Phi, np.eye(2))
    np.testing.assert_allclose(Theta, np.zeros((2, 2)))
