"""The SPASM control law, eq. (29), with the projection adaptive law (39)-(40).

Reading of the garbled symbols (docs/paper.md): the adaptation gain is a separate
``gamma_adapt`` = 0.2, d(lambda_hat)/dt = Proj(-gamma_adapt * s * c * Xi); the surface is
s = c*(theta_hat - theta_c) + n_y_hat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

from pydantic import Field, model_validator

from rps_gcs.config_base import ConfigModel
from rps_gcs.constants import G_MPS2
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
    # (rps_gcs.control.aims); the integral holds while the command sits at a limit and pushes further.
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


class SpasmGains(NamedTuple):
    """Every number spasm_step reads, as floats (the fast engine compiles the same step on them)."""

    gamma_adapt: float
    c: float
    eta: float
    epsilon: float
    k_s: float
    lambda_min: float
    lambda_max: float
    k_i: float
    reference_load: float  # 1.0: surface "reference_load", 0.0: "paper"
    V_over_g_s: float
    A11: float
    A12: float
    u_min_g: float
    u_max_g: float

    @classmethod
    def of(cls, p: SpasmParams, model: LinearModel, u_min_g: float = -math.inf,
           u_max_g: float = math.inf) -> "SpasmGains":
        return cls(p.gamma_adapt, p.c, p.eta, p.epsilon, p.k_s, p.lambda_min, p.lambda_max, p.k_i,
                   1.0 if p.surface == "reference_load" else 0.0, model.V_mps / G_MPS2, float(model.A[0, 0]),
                   float(model.A[0, 1]), u_min_g, u_max_g)


class SpasmState(NamedTuple):
    lambda_hat: float
    inside: float  # 1.0 once lambda_hat has entered [lambda_min, lambda_max]
    integral: float  # of the angle error the integral reads [rad s], with k_i > 0

    @classmethod
    def initial(cls, p: SpasmParams) -> "SpasmState":
        return cls(p.lambda_initial, 1.0 if p.lambda_min <= p.lambda_initial <= p.lambda_max else 0.0, 0.0)


def project(lambda_hat: float, rate: float, lo: float, hi: float) -> float:
    """Eq. (40): stop the estimate at a bound when it is moving further out."""
    if lambda_hat >= hi and rate > 0:
        return 0.0
    if lambda_hat <= lo and rate < 0:
        return 0.0
    return rate


def tanh(x: float) -> float:
    """math.tanh within ~2e-16 absolute, off one exp: (e^2x - 1) / (e^2x + 1), exactly +-1 beyond
    |x| = 20 (as tanh rounds; NaN stays NaN). libm's tanh goes through expm1, twice exp's time: it
    was ~5 % of a fast-engine batch's CPU, one call a tick."""
    if x > 20.0:
        return 1.0
    if x < -20.0:
        return -1.0
    e = math.exp(2.0 * x)
    return (e - 1.0) / (e + 1.0)


def spasm_step(g: SpasmGains, st: SpasmState, theta_hat: float, n_y_hat: float, theta_c: float,
               theta_c_dot: float, theta_c_ddot: float, dt_s: float, e_measured: float,
               use_measured: bool) -> tuple[float, float, float, float, SpasmState]:
    """(u, s, lambda_hat used, xi, next state): the command for this tick from the predicted state,
    then lambda_hat moved by one Euler step of the projected law (40). ``e_measured`` (when
    ``use_measured``): the angle error the integral integrates, else the predicted one. Arithmetic
    and calls of other such functions only: the fast engine compiles it (rps_sim.fast.laws)."""
    e = theta_hat - theta_c
    e_i = e_measured if use_measured else e
    s = g.c * (e + g.k_i * st.integral) + n_y_hat
    xi = -g.A11 * theta_hat - g.A12 * n_y_hat + theta_c_dot
    regressor = g.c * (xi - g.k_i * e_i)  # -(the rate of s on the model but for the load term)
    if g.reference_load != 0.0:
        n_c = g.V_over_g_s * theta_c_dot + math.cos(theta_c) - 1.0
        s -= n_c
        regressor += g.V_over_g_s * theta_c_ddot - math.sin(theta_c) * theta_c_dot
    lam = st.lambda_hat
    u = lam * regressor + n_y_hat - g.eta * tanh(s / g.epsilon) - g.k_s * s
    integral = st.integral
    if g.k_i > 0 and not pushes_past_limit(u, e_i, g.u_min_g, g.u_max_g) and math.isfinite(e_i):
        integral += e_i * dt_s
    rate = project(lam, -g.gamma_adapt * s * regressor, g.lambda_min, g.lambda_max)
    lam_next = lam + rate * dt_s
    if not math.isfinite(lam_next):  # a NaN/inf input must not become the estimate for good
        lam_next = lam
    inside = st.inside
    if inside != 0.0:  # discrete projection: an Euler step may not carry it out again
        lam_next = min(max(lam_next, g.lambda_min), g.lambda_max)
    elif g.lambda_min <= lam_next <= g.lambda_max:
        inside = 1.0
    elif lam_next > g.lambda_max:
        lam_next, inside = g.lambda_max, 1.0
    return u, s, lam, xi, SpasmState(lam_next, inside, integral)


class Spasm:
    def __init__(self, params: SpasmParams, model: LinearModel, u_min_g: float = -math.inf,
                 u_max_g: float = math.inf):
        self.p = params
        self.u_min_g, self.u_max_g = u_min_g, u_max_g
        self.gains = SpasmGains.of(params, model, u_min_g, u_max_g)
        self.state = SpasmState.initial(params)

    @property
    def lambda_hat(self) -> float:
        return self.state.lambda_hat

    @lambda_hat.setter
    def lambda_hat(self, value: float) -> None:
        self.state = self.state._replace(lambda_hat=value)

    @property
    def integral(self) -> float:
        """Of the angle error given to update() [rad s], with k_i > 0."""
        return self.state.integral

    @integral.setter
    def integral(self, value: float) -> None:
        self.state = self.state._replace(integral=value)

    @property
    def V_over_g_s(self) -> float:
        return self.gains.V_over_g_s

    def update(self, theta_hat: float, n_y_hat: float, theta_c: float, theta_c_dot: float,
               dt_s: float, theta_c_ddot: float = 0.0, e_measured: float | None = None) -> SpasmOutput:
        """The command for this tick, from the predicted state; then lambda_hat moves by one
        Euler step of the projected adaptive law. ``e_measured``: the angle error the integral
        integrates (the station's newest measured one), default the predicted error."""
        e_i = 0.0 if e_measured is None else e_measured
        u, s, lam, xi, self.state = spasm_step(self.gains, self.state, theta_hat, n_y_hat, theta_c, theta_c_dot,
                                               theta_c_ddot, dt_s, e_i, e_measured is not None)
        return SpasmOutput(u, s, lam, xi)
