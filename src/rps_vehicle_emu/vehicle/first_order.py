"""The paper's own idealisation as a plant: a first-order CAS (eq. 5) and point-mass kinematics.

    d(n_y)/dt = (n_yc - n_y) / T,   d(gamma)/dt = g (n_y - cos gamma) / V + d_gamma,   V const.

Not a flight model: it exists to separate what the controller does on the model it was
designed for from what it does on the nonlinear vehicle with its three-loop CAS.
"""

from __future__ import annotations

import math

from rps_vehicle_emu.vehicle.model import ResolvedUncertainty
from rps_gcs.constants import G_MPS2
from rps_vehicle_emu.vehicle.vehicle import VehicleSample


class FirstOrderVehicle:
    def __init__(self, T_s: float, V_mps: float, H_m: float, unc: ResolvedUncertainty, plant_rate_hz: float):
        if T_s <= 0 or V_mps <= 0:
            raise ValueError("T_s and V_mps must be > 0")
        self.T_s, self.V_mps, self.H0_m = T_s, V_mps, H_m
        self.uncertainty = unc
        self.dt_s = 1.0 / plant_rate_hz
        self.steps = 0
        self.gamma, self.n_y, self.H = 0.0, 1.0, H_m
        self.n_yc_g = 1.0

    @property
    def t_s(self) -> float:
        return self.steps * self.dt_s

    def command(self, n_yc_g: float) -> None:
        if not math.isfinite(n_yc_g):
            raise ValueError(f"n_yc must be finite, got {n_yc_g!r}")
        self.n_yc_g = n_yc_g

    def advance(self, n_steps: int = 1) -> None:
        h, T, V, g = self.dt_s, self.T_s, self.V_mps, G_MPS2
        amp, w = self.uncertainty.d[2] if self.uncertainty.enabled else (0.0, 0.0)
        e = math.exp(-h / T)
        for _ in range(n_steps):
            t = self.t_s
            # n_y exactly (ZOH), then gamma by the midpoint rule with the mean n_y over the step
            n_new = self.n_yc_g + (self.n_y - self.n_yc_g) * e
            n_mid = 0.5 * (self.n_y + n_new)
            g_mid = self.gamma + 0.5 * h * g * (self.n_y - math.cos(self.gamma)) / V
            self.gamma += h * (g * (n_mid - math.cos(g_mid)) / V + amp * math.sin(w * (t + 0.5 * h)))
            self.H += h * V * math.sin(g_mid)
            self.n_y = n_new
            self.steps += 1

    def sample(self) -> VehicleSample:
        return VehicleSample(self.t_s, self.V_mps, 0.0, self.gamma, g_rate(self), self.H, self.gamma, self.n_y,
                             0.0, 0.0, self.n_yc_g, 0.0)

    def is_finite(self) -> bool:
        return math.isfinite(self.gamma) and math.isfinite(self.n_y)


def g_rate(v: FirstOrderVehicle) -> float:
    return G_MPS2 * (v.n_y - math.cos(v.gamma)) / v.V_mps
