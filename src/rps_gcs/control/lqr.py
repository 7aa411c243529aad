"""LQR baseline on the same two-state model, with integral action on the angle error.

State z = [theta - theta_c, n_y - n_y_ff, integral(theta - theta_c)], where
n_y_ff = (V/g) * d(theta_c)/dt is the load that flies the reference rate. The gain comes from
scipy's continuous algebraic Riccati solver; weights are in the config (docs/results.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are

from pydantic import Field

from rps_gcs.config_base import ConfigModel
from rps_gcs.prediction.linear_model import G_MPS2, LinearModel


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


class Lqr:
    def __init__(self, params: LqrParams, model: LinearModel):
        self.K = lqr_gain(params, model)
        self.model = model
        self.integral = 0.0

    def closed_loop_poles(self) -> np.ndarray:
        A, B = self.model.A, self.model.B
        Aa = np.array([[A[0, 0], A[0, 1], 0.0], [A[1, 0], A[1, 1], 0.0], [1.0, 0.0, 0.0]])
        Ba = np.array([[B[0]], [B[1]], [0.0]])
        return np.linalg.eigvals(Aa - Ba @ self.K[None, :])

    def update(self, theta_hat: float, n_y_hat: float, theta_c: float, theta_c_dot: float,
               dt_s: float) -> LqrOutput:
        n_ff = self.model.V_mps / G_MPS2 * theta_c_dot
        e = theta_hat - theta_c
        k1, k2, k3 = self.K
        u = n_ff - k1 * e - k2 * (n_y_hat - n_ff) - k3 * self.integral
        self.integral += e * dt_s
        return LqrOutput(u, self.integral)
