"""Pilot profiles (raw flight-path-angle command) and the prefilter w_n^2/(s^2 + 2 zeta w_n s + w_n^2).

The prefilter is discretised exactly (zero-order hold on the raw command) at the station's
control period. ``preview(tau)`` answers open point 3 (x_c(t + tau) is unknown): it
propagates the prefilter tau ahead assuming the pilot holds the stick where it is now.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from rps_gcs.config_base import ConfigModel
from rps_gcs.prediction.linear_model import transition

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


def raw_command(p: ProfileParams, t_s: float) -> float:
    """The pilot's unfiltered theta_c at station time t (rad)."""
    if p.kind == "hold" or t_s < p.start_s:
        return 0.0
    tau = t_s - p.start_s
    if p.kind == "step":
        return p.amplitude_rad
    if p.kind == "doublet":
        return p.amplitude_rad if tau < p.width_s else -p.amplitude_rad if tau < 2 * p.width_s else 0.0
    if tau > p.sweep_duration_s:
        return 0.0
    k = (p.sweep_f1_hz - p.sweep_f0_hz) / p.sweep_duration_s  # linear chirp
    return p.amplitude_rad * math.sin(2 * math.pi * (p.sweep_f0_hz * tau + 0.5 * k * tau * tau))


class PrefilterParams(ConfigModel):
    zeta: float = Field(1.0, gt=0, description="damping ratio of the second-order prefilter")
    omega_n_radps: float = Field(0.928, gt=0, description="natural frequency of the prefilter")


class Prefilter:
    """State [x_c, x_c_dot]; exact ZOH discretisation at ``dt_s``."""

    def __init__(self, p: PrefilterParams, dt_s: float):
        w, z = p.omega_n_radps, p.zeta
        self.A = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
        self.B = np.array([0.0, w * w])
        Phi, Theta = transition(self.A, dt_s)
        self._phi, self._gam = Phi, Theta @ self.B
        self.state = np.zeros(2)
        self._preview: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    @property
    def x_c(self) -> float:
        return float(self.state[0])

    @property
    def x_c_dot(self) -> float:
        return float(self.state[1])

    def step(self, raw: float) -> None:
        self.state = self._phi @ self.state + self._gam * raw

    def accel(self, raw: float, x_c: float, x_c_dot: float) -> float:
        """x_c_ddot at the state (x_c, x_c_dot) with the raw command ``raw``."""
        return float(self.A[1, 0] * x_c + self.A[1, 1] * x_c_dot + self.B[1] * raw)

    def preview(self, raw: float, tau_s: float) -> tuple[float, float]:
        """(x_c, x_c_dot) tau_s ahead if the raw command stays at ``raw``."""
        key = round(tau_s * 1e6)
        if key not in self._preview:
            Phi, Theta = transition(self.A, key * 1e-6)
            self._preview[key] = (Phi, Theta @ self.B)
        Phi, gam = self._preview[key]
        x = Phi @ self.state + gam * raw
        return float(x[0]), float(x[1])
