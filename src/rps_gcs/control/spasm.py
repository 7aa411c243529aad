"""The SPASM control law, eq. (29), with the projection adaptive law (39)-(40).

Reading of the garbled symbols (docs/paper.md): the adaptation gain is a separate
``gamma_adapt`` = 0.2, d(lambda_hat)/dt = Proj(-gamma_adapt * s * c * Xi); the surface is
s = c*(theta_hat - theta_c) + n_y_hat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from pydantic import Field, model_validator

from rps_gcs.config_base import ConfigModel
from rps_gcs.control.windup import pushes_past_limit
from rps_gcs.prediction.linear_model import LinearModel


class SpasmParams(ConfigModel):
    gamma_adapt: float = Field(0.2, gt=0, description="adaptation gain of the lambda_hat law (39)")
    c: float = Field(15.0, gt=0, description="sliding-surface slope s = c e + n_y_hat [g/rad]")
    eta: float = Field(5.0, ge=0, description="switching gain [g]")
    epsilon: float = Field(0.1, gt=0, description="boundary layer of tanh(s/epsilon)")
    k_s: float = Field(0.5, ge=0, description="linear surface gain [g per unit s]")
    lambda_min: float = Field(0.1, gt=0, lt=10.0, description="projection bound of lambda_hat [s]")
    lambda_max: float = Field(0.4, gt=0, le=10.0, description="projection bound of lambda_hat [s], > lambda_min")
    lambda_initial: float = Field(0.0, ge=0, description="start of lambda_hat [s], <= lambda_max")
    # the paper's zero start, below lambda_min (docs/paper.md)
    # "paper": s = c (theta_hat - theta_c) + n_y_hat, eq. (29). "reference_load": the load the
    # reference itself needs, n_c = V theta_c_dot / g + cos(theta_c) - 1, is taken out of the
    # surface, s = c e + n_y_hat - n_c, and its rate joins the lambda_hat regressor: on s = 0 the
    # error then decays as exp(-g c t / V) with no lag behind a moving reference and no
    # (1 - cos theta_c)/c offset (docs/real-autopilot.md; not in the paper)
    surface: Literal["paper", "reference_load"] = "paper"
    # Integral action (not in the paper): s gains c k_i * integral(e), so a load bias the surface
    # cannot see (an IMU's angle of attack, a trim offset) leaves no steady angle error; on s = 0
    # the error obeys (V/g) e'' + c e' + c k_i e = 0 (two equal roots at k_i = g c / (4 V)). The
    # Station integrates the newest *measured* error against what it aimed at for that instant
    # (rps_gcs.station.Aims); the integral holds while the command sits at a limit and pushes further.
    k_i: float = Field(0.0, ge=0, le=100.0, description="integral of the measured angle error in the surface [1/s]")

    @model_validator(mode="after")
    def _lambda_order(self) -> "SpasmParams":
        if not self.lambda_min < self.lambda_max:
            raise ValueError(f"lambda_max: must lie in (lambda_min, 10] s, got {self.lambda_max}")
        if self.lambda_initial > self.lambda_max:
            raise ValueError(f"lambda_initial: must lie in [0, lambda_max], got {self.lambda_initial}")
        return self


@dataclass(frozen=True)
class SpasmOutput:
    u_g: float  # incremental n_yc
    s: float
    lambda_hat: float
    xi: float


def project(lambda_hat: float, rate: float, lo: float, hi: float) -> float:
    """Eq. (40): stop the estimate at a bound when it is moving further out."""
    if lambda_hat >= hi and rate > 0:
        return 0.0
    if lambda_hat <= lo and rate < 0:
        return 0.0
    return rate


class Spasm:
    def __init__(self, params: SpasmParams, model: LinearModel, u_min_g: float = -math.inf,
                 u_max_g: float = math.inf):
        self.p = params
        self.u_min_g, self.u_max_g = u_min_g, u_max_g
        self.integral = 0.0  # of the angle error given to update() [rad s], with k_i > 0
        self.A11 = float(model.A[0, 0])
        self.A12 = float(model.A[0, 1])
        self.V_over_g_s = model.V_mps / 9.80665
        self.lambda_hat = params.lambda_initial
        self._inside = params.lambda_min <= self.lambda_hat <= params.lambda_max

    def update(self, theta_hat: float, n_y_hat: float, theta_c: float, theta_c_dot: float,
               dt_s: float, theta_c_ddot: float = 0.0, e_measured: float | None = None) -> SpasmOutput:
        """The command for this tick, from the predicted state; then lambda_hat moves by one
        Euler step of the projected adaptive law. ``e_measured``: the angle error the integral
        integrates (the station's newest measured one), default the predicted error."""
        p = self.p
        e = theta_hat - theta_c
        e_i = e if e_measured is None else e_measured
        s = p.c * (e + p.k_i * self.integral) + n_y_hat
        xi = -self.A11 * theta_hat - self.A12 * n_y_hat + theta_c_dot
        regressor = p.c * (xi - p.k_i * e_i)  # -(the rate of s on the model but for the load term)
        if p.surface == "reference_load":
            n_c = self.V_over_g_s * theta_c_dot + math.cos(theta_c) - 1.0
            s -= n_c
            regressor += self.V_over_g_s * theta_c_ddot - math.sin(theta_c) * theta_c_dot
        lam = self.lambda_hat
        u = lam * regressor + n_y_hat - p.eta * math.tanh(s / p.epsilon) - p.k_s * s
        if p.k_i > 0 and not pushes_past_limit(u, e_i, self.u_min_g, self.u_max_g) and math.isfinite(e_i):
            self.integral += e_i * dt_s
        rate = project(lam, -p.gamma_adapt * s * regressor, p.lambda_min, p.lambda_max)
        lam_next = lam + rate * dt_s
        if not math.isfinite(lam_next):  # a NaN/inf input must not become the estimate for good
            lam_next = lam
        if self._inside:  # discrete projection: an Euler step may not carry it out again
            lam_next = min(max(lam_next, p.lambda_min), p.lambda_max)
        elif p.lambda_min <= lam_next <= p.lambda_max:
            self._inside = True
        elif lam_next > p.lambda_max:
            lam_next, self._inside = p.lambda_max, True
        self.lambda_hat = lam_next
        return SpasmOutput(u, s, lam, xi)
