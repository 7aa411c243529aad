"""LQR baseline on the same two-state model, with integral action on the angle error.

State z = [theta - theta_c, n_y - n_y_ff, integral(theta - theta_c)], where
n_y_ff = (V/g) * d(theta_c)/dt is the load that flies the reference rate. The gain comes from
scipy's continuous algebraic Riccati solver; weights are in the config (docs/results.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.linalg import solve_continuous_are

from pydantic import Field

from rps_gcs.config_base import ConfigModel
from rps_gcs.constants import G_MPS2
from rps_gcs.prediction.linear_model import LinearModel


class LqrParams(ConfigModel):
    q_theta: float = Field(60.0, ge=0, description="state weight on the angle error")
    q_n_y: float = Field(0.5, ge=0, description="state weight on the load error")
    q_integral: float = Field(8.0, ge=0, description="state weight on the integral of the angle error")
    r: float = Field(1.0, gt=0, description="command weight")


def lqr_gain(params: LqrParams, model: LinearModel) -> np.ndarray:
    A, B = model.A, model.B
    Aa = np.array([[A[0, 0], A[0, 1], 0.0], [A[1, 0], A[1, 1], 0.0], [1.0, 0.0, 0.0]])
    Ba = np.array([[B[0]], [B[1]], [0.0]])
    Q = np.diag([params.q_theta, params.q_n_y, params.q_integral])
    R = np.array([[params.r]])
    P = solve_continuous_are(Aa, Ba, Q, R)
    return (np.linalg.solve(R, Ba.T @ P)).ravel()


@dataclass(frozen=True)
class LqrOutput:
    u_g: float
    integral: float


class LqrGains(NamedTuple):
    """Every number lqr_step reads (the fast engine compiles the same step on them)."""

    k_theta: float
    k_n_y: float
    k_integral: float
    V_over_g_s: float

    @classmethod
    def of(cls, p: LqrParams, model: LinearModel) -> "LqrGains":
        k1, k2, k3 = (float(k) for k in lqr_gain(p, model))
        return cls(k1, k2, k3, model.V_mps / G_MPS2)


class LqrState(NamedTuple):
    integral: float  # of the angle error [rad s]


def lqr_step(g: LqrGains, st: LqrState, theta_hat: float, n_y_hat: float, theta_c: float, theta_c_dot: float,
             dt_s: float) -> tuple[float, LqrState]:
    """(u unlimited, next state). Arithmetic only (the fast engine compiles it)."""
    n_ff = g.V_over_g_s * theta_c_dot
    e = theta_hat - theta_c
    u = n_ff - g.k_theta * e - g.k_n_y * (n_y_hat - n_ff) - g.k_integral * st.integral
    return u, LqrState(st.integral + e * dt_s)


class Lqr:
    def __init__(self, params: LqrParams, model: LinearModel):
        self.gains = LqrGains.of(params, model)
        self.K = np.array(self.gains[:3])
        self.model = model
        self.state = LqrState(0.0)

    @property
    def integral(self) -> float:
        return self.state.integral

    @integral.setter
    def integral(self, value: float) -> None:
        self.state = LqrState(value)

    def closed_loop_poles(self) -> np.ndarray:
        A, B = self.model.A, self.model.B
        Aa = np.array([[A[0, 0], A[0, 1], 0.0], [A[1, 0], A[1, 1], 0.0], [1.0, 0.0, 0.0]])
        Ba = np.array([[B[0]], [B[1]], [0.0]])
        return np.linalg.eigvals(Aa - Ba @ self.K[None, :])

    def update(self, theta_hat: float, n_y_hat: float, theta_c: float, theta_c_dot: float,
               dt_s: float) -> LqrOutput:
        u, self.state = lqr_step(self.gains, self.state, theta_hat, n_y_hat, theta_c, theta_c_dot, dt_s)
        return LqrOutput(u, self.state.integral)
