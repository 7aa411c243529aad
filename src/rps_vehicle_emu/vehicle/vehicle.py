"""Stepping the vehicle: fixed-step RK4 at the plant rate, the command held between updates."""

from __future__ import annotations

import math
from dataclasses import dataclass

from rps_vehicle_emu.vehicle.model import (ALPHA, GAMMA, H, Q, V, ResolvedUncertainty, make_dynamics, outputs,
                                           scaled_aero)
from rps_vehicle_emu.vehicle.params import VehicleParams
from rps_vehicle_emu.vehicle.trim import Trim


@dataclass(frozen=True)
class VehicleSample:
    """One measurement of the vehicle, stamped with vehicle time."""

    t_s: float
    V_mps: float
    alpha_rad: float
    gamma_rad: float
    q_radps: float
    H_m: float
    pitch_rad: float
    n_y_g: float
    elevator_rad: float
    thrust_n: float
    n_yc_g: float
    mach: float


class Vehicle:
    """The vehicle core. ``advance(n_steps)`` integrates with the current command held."""

    def __init__(self, params: VehicleParams, unc: ResolvedUncertainty, trimmed: Trim, plant_rate_hz: float,
                 t0_s: float = 0.0):
        if plant_rate_hz < 500.0:
            raise ValueError(f"plant_rate_hz: must be >= 500 (got {plant_rate_hz})")
        self.params = params
        self.uncertainty = unc
        self.trim = trimmed
        self.dt_s = 1.0 / plant_rate_hz
        self._f = make_dynamics(params, unc, trimmed.speed_ref)
        self._aero = scaled_aero(params.aero, unc)
        self.x = list(trimmed.x0)
        self.steps = 0
        self.t0_s = t0_s
        self.n_yc_g = trimmed.n_y_g

    @property
    def t_s(self) -> float:
        return self.t0_s + self.steps * self.dt_s  # integer step count: no drift

    def command(self, n_yc_g: float) -> None:
        """Hold this total normal-load command until the next call."""
        if not math.isfinite(n_yc_g):
            raise ValueError(f"n_yc must be finite, got {n_yc_g!r}")
        self.n_yc_g = n_yc_g

    def advance(self, n_steps: int = 1) -> None:
        """Classical RK4, ``n_steps`` steps of ``dt_s``, command held (unrolled: the hot path)."""
        f, h, u = self._f, self.dt_s, self.n_yc_g
        hh, h6 = 0.5 * h, h / 6.0
        x = self.x
        for _ in range(n_steps):
            t = self.t0_s + self.steps * h
            a0, a1, a2, a3, a4, a5, a6, a7 = x
            k1 = f(t, x, u)
            k2 = f(t + hh, [a0 + hh * k1[0], a1 + hh * k1[1], a2 + hh * k1[2], a3 + hh * k1[3],
                            a4 + hh * k1[4], a5 + hh * k1[5], a6 + hh * k1[6], a7 + hh * k1[7]], u)
            k3 = f(t + hh, [a0 + hh * k2[0], a1 + hh * k2[1], a2 + hh * k2[2], a3 + hh * k2[3],
                            a4 + hh * k2[4], a5 + hh * k2[5], a6 + hh * k2[6], a7 + hh * k2[7]], u)
            k4 = f(t + h, [a0 + h * k3[0], a1 + h * k3[1], a2 + h * k3[2], a3 + h * k3[3],
                           a4 + h * k3[4], a5 + h * k3[5], a6 + h * k3[6], a7 + h * k3[7]], u)
            x = [xi + h6 * (d1 + 2.0 * d2 + 2.0 * d3 + d4) for xi, d1, d2, d3, d4 in zip(x, k1, k2, k3, k4)]
            self.steps += 1
        self.x = x

    def sample(self) -> VehicleSample:
        x, t = self.x, self.t_s
        o = outputs(self.params, self._aero, self.uncertainty, t, x)
        return VehicleSample(t, x[V], x[ALPHA], x[GAMMA], x[Q], x[H], o.pitch_rad, o.n_y_g, o.elevator_rad,
                             x[6], self.n_yc_g, o.mach)

    def is_finite(self) -> bool:
        return all(math.isfinite(v) for v in self.x)
