"""Trim: the state in which the vehicle flies straight at V0, H0, gamma0 with the CAS holding it."""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import fsolve

from rps_vehicle_emu.vehicle.atmosphere import density_kgpm3, speed_of_sound_mps
from rps_vehicle_emu.vehicle.model import N_STATES, ResolvedUncertainty, SpeedReference, coefficients, scaled_aero
from rps_gcs.constants import G_MPS2
from rps_vehicle_emu.vehicle.params import VehicleParams


class TrimError(RuntimeError):
    """No trim exists at the requested flight condition for this coefficient set."""


@dataclass(frozen=True)
class Trim:
    x0: tuple[float, ...]
    alpha_rad: float
    elevator_rad: float
    thrust_n: float
    n_y_g: float  # = cos(gamma0)
    speed_ref: SpeedReference


def trim(p: VehicleParams, unc: ResolvedUncertainty, v_mps: float, h_m: float, gamma_rad: float = 0.0) -> Trim:
    """Solve L = m g cos(gamma), C_M = 0 for (alpha, delta_e), then T = D + m g sin(gamma).

    The vehicle trims on its *true* coefficients (uncertainty included): it starts in
    equilibrium; the ground station's model never sees these numbers."""
    a = scaled_aero(p.aero, unc)
    af = p.airframe
    qbar_s = 0.5 * density_kgpm3(p.atmosphere, h_m) * v_mps**2 * af.wing_area_m2
    mach = v_mps / speed_of_sound_mps(p.atmosphere, h_m)
    weight = af.mass_kg * G_MPS2

    def residual(z):
        cl, _, cm = coefficients(a, z[0], z[1], mach)
        return [qbar_s * cl / weight - math.cos(gamma_rad), cm]

    sol, _, _, msg = fsolve(residual, [0.05, 0.0], full_output=True, xtol=1e-12)
    alpha, de = float(sol[0]), float(sol[1])
    if max(abs(r) for r in residual(sol)) > 1e-9:
        raise TrimError(f"no trim at V={v_mps} m/s, H={h_m} m: {msg}")
    if abs(de) > af.elevator_limit_rad or not -0.35 < alpha < 0.35:
        raise TrimError(f"trim outside limits: alpha={alpha:.4f} rad, elevator={de:.4f} rad")
    _, cd, _ = coefficients(a, alpha, de, mach)
    thrust = qbar_s * cd + weight * math.sin(gamma_rad)
    z_cas = alpha + de / (p.cas.k_q * p.cas.k_alpha)  # q = 0: k_q*k_alpha*(z - alpha) = de
    x0 = [0.0] * N_STATES
    x0[0:6] = [v_mps, alpha, gamma_rad, 0.0, h_m, z_cas]
    x0[6] = thrust
    return Trim(tuple(x0), alpha, de, thrust, math.cos(gamma_rad), SpeedReference(v_mps, thrust, gamma_rad))
