"""Longitudinal equations of motion, eqs. (1)-(3), closed by the three-loop CAS.

State vector ``x`` (plain floats, SI units, angles in rad):

====  =========  ==========================================================
 idx  name       meaning
====  =========  ==========================================================
  0   V          airspeed [m/s]
  1   alpha      angle of attack [rad]
  2   gamma      flight-path angle [rad]  (the paper's theta)
  3   q          pitch rate [rad/s]
  4   H          altitude [m]
  5   z_cas      CAS integrator: integral of k_ny*(n_yc - n_y) [rad]
  6   thrust     engine thrust [N] (speed hold, not in the paper)
  7   ev_int     speed-hold integrator: integral of (V_ref - V) [m]
====  =========  ==========================================================

The input ``n_yc`` is the *total* normal-load command in g (1.0 in level flight).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable

from rps_vehicle_emu.vehicle.atmosphere import density_kgpm3, speed_of_sound_mps
from rps_gcs.constants import G_MPS2
from rps_vehicle_emu.vehicle.params import Aero, Uncertainty, VehicleParams

V, ALPHA, GAMMA, Q, H, Z_CAS, THRUST, EV_INT = range(8)
STATE_NAMES = ("V_mps", "alpha_rad", "gamma_rad", "q_radps", "H_m", "z_cas_rad", "thrust_n", "ev_int_m")
N_STATES = 8

Dynamics = Callable[[float, list[float], float], list[float]]


@dataclass(frozen=True)
class ResolvedUncertainty:
    """Uncertainty with every Delta fixed to a number (random mode already drawn)."""

    enabled: bool
    d: tuple[tuple[float, float], ...]  # (amplitude, omega) for V, alpha, gamma, q, n_y
    delta_drag: float
    delta_lift: float
    delta_moment: float

    @staticmethod
    def none() -> "ResolvedUncertainty":
        return ResolvedUncertainty(False, ((0.0, 0.0),) * 5, 0.0, 0.0, 0.0)

    @staticmethod
    def resolve(u: Uncertainty, rng) -> "ResolvedUncertainty":
        """Fix the Deltas: as given (``fixed``) or drawn uniformly in ±|value| (``random``)."""
        if not u.enabled:
            return ResolvedUncertainty.none()
        deltas = [u.delta_drag, u.delta_lift, u.delta_moment]
        if u.mode == "random":
            deltas = [float(rng.uniform(-abs(d), abs(d))) for d in deltas]
        d = tuple((di.amplitude, di.omega_radps) for di in
                  (u.d_v_mps2, u.d_alpha_radps, u.d_gamma_radps, u.d_q_radps2, u.d_ny_g))
        return ResolvedUncertainty(True, d, *deltas)


@dataclass(frozen=True)
class SpeedReference:
    """What the speed hold steers to, fixed at trim."""

    v_ref_mps: float
    thrust_trim_n: float
    gamma_trim_rad: float


@functools.lru_cache(maxsize=64)  # both arguments frozen: trim, the Vehicle and its dynamics ask for the same set
def scaled_aero(aero: Aero, unc: ResolvedUncertainty) -> Aero:
    """Apply Delta_D, Delta_L, Delta_M as relative changes of every term of C_D, C_L, C_M."""
    kd, kl, km = 1.0 + unc.delta_drag, 1.0 + unc.delta_lift, 1.0 + unc.delta_moment
    values = {}
    for name, value in aero.model_dump().items():
        k = kd if name.startswith("cd_") else kl if name.startswith("cl_") else km
        values[name] = value * k
    return Aero(**values)


def coefficients(a: Aero, alpha: float, de: float, mach: float) -> tuple[float, float, float]:
    """(C_L, C_D, C_M) of eq. (3)."""
    cl = (a.cl_0 + a.cl_alpha * alpha + a.cl_de * de + a.cl_ma * mach + a.cl_alpha2 * alpha * alpha
          + a.cl_alpha_de * alpha * de + a.cl_ma_alpha * mach * alpha + a.cl_ma_de * mach * de)
    cd = (a.cd_0 + a.cd_alpha * alpha + a.cd_de * de + a.cd_ma * mach + a.cd_ma_alpha * mach * alpha
          + a.cd_ma_de * mach * de + a.cd_ma2 * mach * mach)
    cm = (a.cm_0 + a.cm_alpha * alpha + a.cm_de * de + a.cm_alpha2 * alpha * alpha
          + a.cm_alpha_de * alpha * de + a.cm_ma_alpha * mach * alpha + a.cm_ma_de * mach * de)
    return cl, cd, cm


def cas_elevator_rad(p: VehicleParams, x: list[float]) -> float:
    """The CAS elevator law, limited to the actuator's travel."""
    c = p.cas
    de = c.k_q * (c.k_alpha * (x[Z_CAS] - x[ALPHA]) - x[Q])
    lim = p.airframe.elevator_limit_rad
    return lim if de > lim else -lim if de < -lim else de


CL_TERMS = ("cl_0", "cl_alpha", "cl_de", "cl_ma", "cl_alpha2", "cl_alpha_de", "cl_ma_alpha", "cl_ma_de")
CD_TERMS = ("cd_0", "cd_alpha", "cd_de", "cd_ma", "cd_ma_alpha", "cd_ma_de", "cd_ma2")
CM_TERMS = ("cm_0", "cm_alpha", "cm_de", "cm_alpha2", "cm_alpha_de", "cm_ma_alpha", "cm_ma_de")


def _terms(aero, names: tuple[str, ...]) -> tuple[float, ...]:
    return tuple(getattr(aero, n) for n in names)


def make_dynamics(p: VehicleParams, unc: ResolvedUncertainty, ref: SpeedReference) -> Dynamics:
    """Return ``f(t, x, n_yc) -> dx/dt``. Constants are bound once: this is the hot path."""
    a = scaled_aero(p.aero, unc)
    af, atm, cas, sh = p.airframe, p.atmosphere, p.cas, p.speed_hold
    m, S, cbar, iyy, g = af.mass_kg, af.wing_area_m2, af.mean_chord_m, af.iyy_kgm2, G_MPS2
    mg = m * g
    rho0, h0, hs = atm.rho0_kgpm3, atm.h0_m, atm.scale_height_m
    t0k, lapse, gr = atm.sea_level_temp_k, atm.lapse_rate_kpm, 1.4 * 287.053
    k_ny, k_alpha, k_q, lim = cas.k_ny, cas.k_alpha, cas.k_q, af.elevator_limit_rad
    (dva, dvw), (daa, daw), (dga, dgw), (dqa, dqw), (dna, dnw) = unc.d
    use_d, hold = unc.enabled, sh.enabled
    kp, ki, tau_e, fmax = sh.kp_per_s, sh.ki_per_s2, sh.engine_lag_s, sh.thrust_max_n
    v_ref, f_trim, sin_g_trim = ref.v_ref_mps, ref.thrust_trim_n, math.sin(ref.gamma_trim_rad)
    sin, cos, exp, sqrt = math.sin, math.cos, math.exp, math.sqrt
    # the coefficients as locals too (a pydantic model's attribute read costs ~3x a dataclass's)
    cl_0, cl_alpha, cl_de, cl_ma, cl_alpha2, cl_alpha_de, cl_ma_alpha, cl_ma_de = _terms(a, CL_TERMS)
    cd_0, cd_alpha, cd_de, cd_ma, cd_ma_alpha, cd_ma_de, cd_ma2 = _terms(a, CD_TERMS)
    cm_0, cm_alpha, cm_de, cm_alpha2, cm_alpha_de, cm_ma_alpha, cm_ma_de = _terms(a, CM_TERMS)

    def f(t: float, x: list[float], n_yc: float) -> list[float]:
        v, alpha, gamma, q, h, z, thrust, ev = x
        de = k_q * (k_alpha * (z - alpha) - q)
        de = lim if de > lim else -lim if de < -lim else de
        rho = rho0 * exp(-(h - h0) / hs)
        qbar_s = 0.5 * rho * v * v * S
        temp_k = t0k - lapse * (h if h < 11000.0 else 11000.0)
        mach = v / sqrt(gr * (temp_k if temp_k > 150.0 else 150.0))
        # coefficients() inlined, the hot path (tests/vehicle/test_dynamics_inlined.py holds them equal)
        cl = (cl_0 + cl_alpha * alpha + cl_de * de + cl_ma * mach + cl_alpha2 * alpha * alpha
              + cl_alpha_de * alpha * de + cl_ma_alpha * mach * alpha + cl_ma_de * mach * de)
        cd = (cd_0 + cd_alpha * alpha + cd_de * de + cd_ma * mach + cd_ma_alpha * mach * alpha
              + cd_ma_de * mach * de + cd_ma2 * mach * mach)
        cm = (cm_0 + cm_alpha * alpha + cm_de * de + cm_alpha2 * alpha * alpha
              + cm_alpha_de * alpha * de + cm_ma_alpha * mach * alpha + cm_ma_de * mach * de)
        lift = qbar_s * cl
        drag = qbar_s * cd
        sg, cg = sin(gamma), cos(gamma)
        l_mv = lift / (m * v)
        n_y = lift / mg
        v_dot = (thrust - drag) / m - g * sg
        g_cg_v = g * cg / v
        alpha_dot = -l_mv + q + g_cg_v
        gamma_dot = l_mv - g_cg_v
        q_dot = qbar_s * cbar * cm / iyy
        if use_d:
            v_dot += dva * sin(dvw * t)
            alpha_dot += daa * sin(daw * t)
            gamma_dot += dga * sin(dgw * t)
            q_dot += dqa * sin(dqw * t)
            n_y += dna * sin(dnw * t)
        ev_err = v_ref - v
        if hold:
            f_cmd = f_trim + m * g * (sg - sin_g_trim) + m * (kp * ev_err + ki * ev)
            f_cmd = 0.0 if f_cmd < 0.0 else fmax if f_cmd > fmax else f_cmd
            thrust_dot = (f_cmd - thrust) / tau_e
        else:
            thrust_dot = 0.0
        return [v_dot, alpha_dot, gamma_dot, q_dot, v * sg, k_ny * (n_yc - n_y), thrust_dot, ev_err]

    return f


@dataclass(frozen=True)
class Outputs:
    """What the vehicle's sensors and CAS would report at one instant."""

    n_y_g: float  # total normal load factor L/(m g) + d_ny
    elevator_rad: float
    mach: float
    pitch_rad: float  # theta_pitch = alpha + gamma
    climb_mps: float


def outputs(p: VehicleParams, a: Aero, unc: ResolvedUncertainty, t: float, x: list[float]) -> Outputs:
    """Sensor-level outputs; ``a`` is the vehicle's true (``scaled_aero``) coefficient set."""
    de = cas_elevator_rad(p, x)
    rho = density_kgpm3(p.atmosphere, x[H])
    mach = x[V] / speed_of_sound_mps(p.atmosphere, x[H])
    cl, _, _ = coefficients(a, x[ALPHA], de, mach)
    n_y = 0.5 * rho * x[V] ** 2 * p.airframe.wing_area_m2 * cl / (p.airframe.mass_kg * G_MPS2)
    if unc.enabled:
        amp, w = unc.d[4]
        n_y += amp * math.sin(w * t)
    return Outputs(n_y, de, mach, x[ALPHA] + x[GAMMA], x[V] * math.sin(x[GAMMA]))
