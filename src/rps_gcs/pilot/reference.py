"""Pilot profiles (raw flight-path-angle command) and the prefilter w_n^2/(s^2 + 2 zeta w_n s + w_n^2).

The prefilter is discretised exactly (zero-order hold on the raw command) at the station's
control period. ``preview(tau)`` answers open point 3 (x_c(t + tau) is unknown): it
propagates the prefilter tau ahead assuming the pilot holds the stick where it is now.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
from pydantic import Field, model_validator

from rps_gcs.config_base import ConfigModel
from rps_gcs.prediction.linear_model import StepGains, linear_step, transition

ProfileKind = Literal["step", "doublet", "sweep", "hold"]


class ProfileParams(ConfigModel):
    kind: ProfileKind = "step"
    amplitude_rad: float = Field(0.35, ge=-1.2, le=1.2, description="flight-path-angle command of the profile")
    start_s: float = Field(0.0, ge=0)
    width_s: float = Field(4.0, gt=0, description="doublet: duration of each half")
    sweep_f0_hz: float = Field(0.02, gt=0, le=50.0)
    sweep_f1_hz: float = Field(0.5, gt=0, le=50.0, description="> sweep_f0_hz")
    sweep_duration_s: float = Field(30.0, gt=0)

    @model_validator(mode="after")
    def _sweep_order(self) -> "ProfileParams":
        if not self.sweep_f0_hz < self.sweep_f1_hz:
            raise ValueError(f"sweep_f1_hz: must lie in (sweep_f0_hz, 50] Hz, got {self.sweep_f1_hz}")
        return self


PROFILE_KINDS: tuple[ProfileKind, ...] = ("hold", "step", "doublet", "sweep")  # ProfileGains.kind's codes


class ProfileGains(NamedTuple):
    """A profile's numbers as floats (``kind``: its index in PROFILE_KINDS), for profile_command."""

    kind: float
    amplitude_rad: float
    start_s: float
    width_s: float
    sweep_f0_hz: float
    sweep_f1_hz: float
    sweep_duration_s: float

    @classmethod
    def of(cls, p: ProfileParams) -> "ProfileGains":
        return cls(float(PROFILE_KINDS.index(p.kind)), p.amplitude_rad, p.start_s, p.width_s, p.sweep_f0_hz,
                   p.sweep_f1_hz, p.sweep_duration_s)


def profile_command(g: ProfileGains, t_s: float) -> float:
    """The pilot's unfiltered theta_c at station time t (rad). Arithmetic only (the fast engine
    compiles it: rps_sim.fast.laws)."""
    if g.kind == 0.0 or t_s < g.start_s:  # hold
        return 0.0
    tau = t_s - g.start_s
    if g.kind == 1.0:  # step
        return g.amplitude_rad
    if g.kind == 2.0:  # doublet
        return g.amplitude_rad if tau < g.width_s else -g.amplitude_rad if tau < 2 * g.width_s else 0.0
    if tau > g.sweep_duration_s:
        return 0.0
    k = (g.sweep_f1_hz - g.sweep_f0_hz) / g.sweep_duration_s  # linear chirp
    return g.amplitude_rad * math.sin(2 * math.pi * (g.sweep_f0_hz * tau + 0.5 * k * tau * tau))


def raw_command(p: ProfileParams, t_s: float) -> float:
    """The pilot's unfiltered theta_c at station time t (rad)."""
    return profile_command(ProfileGains.of(p), t_s)


class PrefilterParams(ConfigModel):
    zeta: float = Field(1.0, gt=0, description="damping ratio of the second-order prefilter")
    omega_n_radps: float = Field(0.928, gt=0, description="natural frequency of the prefilter")


class PrefilterGains(NamedTuple):
    """The prefilter's ZOH step at the control period and its second row (for x_c_ddot)."""

    step: StepGains
    a10: float
    a11: float
    b1: float


def prefilter_accel(g: PrefilterGains, raw: float, x_c: float, x_c_dot: float) -> float:
    """x_c_ddot at the state (x_c, x_c_dot) with the raw command ``raw``."""
    return g.a10 * x_c + g.a11 * x_c_dot + g.b1 * raw


class Prefilter:
    """State [x_c, x_c_dot]; exact ZOH discretisation at ``dt_s``."""

    def __init__(self, p: PrefilterParams, dt_s: float):
        w, z = p.omega_n_radps, p.zeta
        self.A = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
        self.B = np.array([0.0, w * w])
        Phi, Theta = transition(self.A, dt_s)
        self.gains = PrefilterGains(StepGains.of(Phi, Theta @ self.B), float(self.A[1, 0]), float(self.A[1, 1]),
                                    float(self.B[1]))
        self.state = np.zeros(2)
        self._preview: dict[int, StepGains] = {}

    @property
    def x_c(self) -> float:
        return float(self.state[0])

    @property
    def x_c_dot(self) -> float:
        return float(self.state[1])

    def step(self, raw: float) -> None:
        self.state = np.array(linear_step(self.gains.step, float(self.state[0]), float(self.state[1]), raw))

    def accel(self, raw: float, x_c: float, x_c_dot: float) -> float:
        """x_c_ddot at the state (x_c, x_c_dot) with the raw command ``raw``."""
        return prefilter_accel(self.gains, raw, x_c, x_c_dot)

    def preview_gains(self, tau_s: float) -> StepGains:
        """The step tau_s ahead with the raw command held (tau_s rounded to 1 µs, remembered)."""
        key = round(tau_s * 1e6)
        got = self._preview.get(key)
        if got is None:
            Phi, Theta = transition(self.A, key * 1e-6)
            got = self._preview[key] = StepGains.of(Phi, Theta @ self.B)
        return got

    def preview(self, raw: float, tau_s: float) -> tuple[float, float]:
        """(x_c, x_c_dot) tau_s ahead if the raw command stays at ``raw``."""
        return linear_step(self.preview_gains(tau_s), float(self.state[0]), float(self.state[1]), raw)
