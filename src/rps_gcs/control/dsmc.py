"""DSMC, the rps controller beyond the paper: a discrete-time integral sliding-mode law with the
reference's own load fed forward.

What it fixes in SPASM (docs/results.md, "Corrections"):
- **surface feed-forward.** s = c·e + (n̂ − n_c) + k_i·∫e with n_c = (V/g)·θ̇_c + cos θ_c − 1, the
  load that flies the reference: on s = 0 the angle error no longer pays for the climb
  (SPASM's s = c·e + n̂ lags by n_y/c), and there is no (1 − cos θ_c)/c type-0 offset.
- **re-linearisation at the current γ.** The angle rate in the law is g/V·(n̂ + 1 − cos θ̂),
  not the model's g/V·n̂ linearised at θ₀ = 0.
- **integral action** (k_i·∫e inside the surface) removes the offsets the d_i and the Δ_i
  leave; the integral stops while the command is held at a limit (anti-windup).
- **discrete-time reaching law.** The command is the one that, on the station's model with a
  zero-order hold over one control period h, moves s to (1 − q)·s − h·η·sat(s/φ) in one tick,
  q = 1 − e^{−κh}, φ = 2ηh/(1 − q): the per-tick contraction lies in [0, 1) at every rate, so
  the loop cannot chatter at 50 Hz the way SPASM's continuous law does with ε = 0.1.

On s = 0 the error obeys ë + (g·c/V)·ė + (g·k_i/V)·e = 0; the defaults put both roots at
−1 rad/s. Pure: the state is ∫e and the previous command's saturation flag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from pydantic import Field

from rps_gcs.config_base import ConfigModel
from rps_gcs.constants import G_MPS2
from rps_gcs.control.windup import pushes_past_limit
from rps_gcs.prediction.linear_model import LinearModel


class DsmcParams(ConfigModel):
    c: float = Field(50.0, gt=0, le=1000.0, description="surface slope on the angle error [g/rad]")
    k_i: float = Field(25.0, ge=0, le=1000.0, description="integral of the angle error in the surface [g/(rad s)]")
    kappa: float = Field(4.0, ge=0, le=1000.0, description="reaching rate of s [1/s]")
    # off by default: sized for the first-order model it chatters on the three-loop CAS
    # (0.66 g p-p in Case I at eta = 1)
    eta: float = Field(0.0, ge=0, le=100.0,
                       description="switching gain [g/s] in a boundary layer sized for the control period")


@dataclass(frozen=True)
class DsmcOutput:
    u_g: float  # incremental n_yc (unlimited)
    s: float
    integral: float


class DsmcGains(NamedTuple):
    """Every number dsmc_step reads, as floats (the fast engine compiles the same step on them)."""

    c: float
    k_i: float
    kappa: float
    eta: float
    V_over_g_s: float
    T_s: float
    u_min_g: float
    u_max_g: float

    @classmethod
    def of(cls, p: DsmcParams, model: LinearModel, u_min_g: float, u_max_g: float) -> "DsmcGains":
        return cls(p.c, p.k_i, p.kappa, p.eta, model.V_mps / G_MPS2, model.T_s, u_min_g, u_max_g)


class DsmcState(NamedTuple):
    integral: float  # of the angle error [rad s]


def dsmc_step(g: DsmcGains, st: DsmcState, theta_hat: float, n_y_hat: float, theta_c: float, theta_c_dot: float,
              theta_c_ddot: float, dt_s: float) -> tuple[float, float, DsmcState]:
    """(u unlimited, s, next state): the command for this tick from the predicted state and the
    previewed reference. Arithmetic only (the fast engine compiles it: rps_sim.fast.laws)."""
    h = dt_s
    e = theta_hat - theta_c
    n_c = g.V_over_g_s * theta_c_dot + math.cos(theta_c) - 1.0
    n_c_dot = g.V_over_g_s * theta_c_ddot - math.sin(theta_c) * theta_c_dot
    e_dot = (n_y_hat + 1.0 - math.cos(theta_hat)) / g.V_over_g_s - theta_c_dot
    s = g.c * e + (n_y_hat - n_c) + g.k_i * st.integral
    q = 1.0 - math.exp(-g.kappa * h)
    phi = max(2.0 * g.eta * h / (1.0 - q), 1e-9)
    beta = 1.0 - math.exp(-h / g.T_s)  # share of a step in u that n_y follows within one tick
    # s_{k+1} - s_k on the model: beta (u - n_y) + h (c e_dot + k_i e - n_c_dot) = -q s - h eta sat(s/phi)
    reach = -q * s - h * g.eta * max(-1.0, min(1.0, s / phi))
    u = n_y_hat + (reach - h * (g.c * e_dot + g.k_i * e - n_c_dot)) / beta
    integral = st.integral
    if not pushes_past_limit(u, e, g.u_min_g, g.u_max_g) and math.isfinite(e):  # anti-windup
        integral += e * h
    return u, s, DsmcState(integral)


class Dsmc:
    def __init__(self, params: DsmcParams, model: LinearModel, u_min_g: float, u_max_g: float):
        self.p = params
        self.u_min_g, self.u_max_g = u_min_g, u_max_g
        self.gains = DsmcGains.of(params, model, u_min_g, u_max_g)
        self.state = DsmcState(0.0)

    @property
    def integral(self) -> float:
        return self.state.integral

    @integral.setter
    def integral(self, value: float) -> None:
        self.state = DsmcState(value)

    def update(self, theta_hat: float, n_y_hat: float, theta_c: float, theta_c_dot: float,
               dt_s: float, theta_c_ddot: float = 0.0) -> DsmcOutput:
        """The command for this tick from the predicted state and the previewed reference."""
        u, s, self.state = dsmc_step(self.gains, self.state, theta_hat, n_y_hat, theta_c, theta_c_dot, theta_c_ddot,
                                     dt_s)
        return DsmcOutput(u, s, self.state.integral)
