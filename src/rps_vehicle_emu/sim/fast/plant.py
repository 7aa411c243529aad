"""The plants as numba kernels: the equations of vehicle/model.py (``make_dynamics``'s ``f``,
``outputs``), vehicle/vehicle.py (RK4, ``sample``) and vehicle/first_order.py on the constants
pack.py reads from the trimmed reference Vehicle. ``sample`` and the first-order plant repeat the
reference's operations in its order; the RK4 derivative is the same equations arranged for a short
dependency chain (a step is four derivatives in series, so their latency is the plant's speed):
stages 2-4 take exp/sqrt/sin/cos off the first stage's (``stage_air``), divisions by constants are
products with their reciprocals, the divisions by V and the speed of sound run beside the rest,
and the coefficient sums are trees with the Mach terms added last. Only the round-off differs
(tests/sim/test_fast_engine.py: every array within 1e-9 of the reference).

State: ``x`` float64[8] (model.py's order), the held command ``n_yc`` and the step count.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rps_vehicle_emu.sim.fast.layout import (CBAR_M, CD0, CD_A, CD_DE, CD_MA, CD_MA2, CD_MAA, CD_MADE, CL0, CL_A,
                                             CL_A2, CL_ADE, CL_DE, CL_MA, CL_MAA, CL_MADE, CM0, CM_A, CM_A2, CM_ADE,
                                             CM_DE, CM_MAA, CM_MADE, DAA, DAW, DE_LIM, DGA, DGW, DNA, DNW, DQA, DQW,
                                             DVA, DVW, F_TRIM, FMAX, FO_AMP, FO_T, FO_V, FO_W, GR, H0, HOLD, HS,
                                             IYY, K_ALPHA, K_NY, K_Q, KI, KP, LAPSE, M_KG, MG, RHO0, S_M2, SIN_G_TRIM,
                                             T0K, TAU_E, USE_D, V_REF, G, DT)


# The d_i as the loop meets them: at t_k = k h, t_k + h/2 and t_k + h of every RK4 step, and at the
# samples (t_k). Instead of ten libm sines a step (or a table of them), each channel's
# (sin w t, cos w t) is carried from step to step and turned by w h/2 twice (the addition
# theorem: two products and a sum per component), then formed afresh by libm every OSC_RESYNC
# steps, so the rotations' round-off (a few ulp a step, adding up) stays below 1e-13 of the
# amplitude. The values are sin(w (k h)) in exact arithmetic where the reference evaluates libm's
# sin at the rounded float of t: the two differ by round-off only.
OSC_RESYNC = 256


@njit(cache=True, inline="always")
def osc_at(P, t):
    """(sin w_i t for the five channels, then cos w_i t), from libm."""
    return (math.sin(P[DVW] * t), math.sin(P[DAW] * t), math.sin(P[DGW] * t), math.sin(P[DQW] * t),
            math.sin(P[DNW] * t), math.cos(P[DVW] * t), math.cos(P[DAW] * t), math.cos(P[DGW] * t),
            math.cos(P[DQW] * t), math.cos(P[DNW] * t))


@njit(cache=True, inline="always")
def osc_turn(o, r):
    """``o`` (osc_at's layout) turned by the angles whose (sin, cos) are ``r`` (the same layout)."""
    return (o[0] * r[5] + o[5] * r[0], o[1] * r[6] + o[6] * r[1], o[2] * r[7] + o[7] * r[2],
            o[3] * r[8] + o[8] * r[3], o[4] * r[9] + o[9] * r[4],
            o[5] * r[5] - o[0] * r[0], o[6] * r[6] - o[1] * r[1], o[7] * r[7] - o[2] * r[2],
            o[8] * r[8] - o[3] * r[3], o[9] * r[9] - o[4] * r[4])


@njit(cache=True, inline="always")
def osc_d(P, o):
    """(d_V, d_alpha, d_gamma, d_q, d_ny) of the oscillator state ``o``."""
    return P[DVA] * o[0], P[DAA] * o[1], P[DGA] * o[2], P[DQA] * o[3], P[DNA] * o[4]


@njit(cache=True, inline="always")
def elevator(P, alpha, q, z):
    de = P[K_Q] * (P[K_ALPHA] * (z - alpha) - q)
    lim = P[DE_LIM]
    return lim if de > lim else -lim if de < -lim else de


@njit(cache=True, inline="always")
def mach_of(P, v, h):
    temp_k = P[T0K] - P[LAPSE] * (h if h < 11000.0 else 11000.0)
    return v / math.sqrt(P[GR] * (temp_k if temp_k > 150.0 else 150.0))


@njit(cache=True, inline="always")
def lift_coefficient(P, alpha, de, mach):
    return (P[CL0] + P[CL_A] * alpha + P[CL_DE] * de + P[CL_MA] * mach + P[CL_A2] * alpha * alpha
            + P[CL_ADE] * alpha * de + P[CL_MAA] * mach * alpha + P[CL_MADE] * mach * de)


@njit(cache=True, inline="always")
def air(P, h, gamma):
    """(rho, 1 / sqrt(R T), sin gamma, cos gamma): the transcendental part of eqs. (1)-(3) at (h, gamma)."""
    temp_k = P[T0K] - P[LAPSE] * (h if h < 11000.0 else 11000.0)
    return (P[RHO0] * math.exp(-(h - P[H0]) / P[HS]), 1.0 / math.sqrt(P[GR] * (temp_k if temp_k > 150.0 else 150.0)),
            math.sin(gamma), math.cos(gamma))


# Beyond these the stage values come from libm (stage_air); inside, the truncated series' first
# dropped terms are below a tenth of the double's 1.1e-16 (in a step of Case II the increments
# are ~1e-4 rad, ~1e-6 and ~1e-7).
NEAR_GAMMA, NEAR_EXP, NEAR_TEMP = 1e-3, 1e-4, 1e-4


@njit(cache=True, inline="always")
def stage_air(P, base, h0, g0, h, gamma):
    """air(P, h, gamma) for an RK4 stage near the step's first point (h0, g0) whose air() is
    ``base``: by the addition theorems off the first point's libm values (sin(g0 + e) = sin g0 cos e
    + cos g0 sin e, exp(a + e) = exp(a) exp(e), 1/sqrt(T + e) = (1/sqrt(T)) (1 + e/T)^(-1/2)) with the small
    increment's series; libm itself when the increment is not small or the temperature law
    switches branch. The result differs from libm's by round-off only (a few ulp); with base_air
    it leaves libm one exp/sqrt/sin/cos set in 32 of those an RK4 step evaluates."""
    rho0, a0, s0, c0 = base
    e = gamma - g0
    dh = h - h0
    x = dh * (-1.0 / P[HS])  # the factors hang on the step's first point only: off the stage's chain
    t0 = P[T0K] - P[LAPSE] * h0
    eta = dh * (-P[LAPSE] / t0)
    if (abs(e) > NEAR_GAMMA or abs(x) > NEAR_EXP or abs(eta) > NEAR_TEMP or h0 >= 11000.0 or h >= 11000.0
            or t0 <= 150.0 or t0 - P[LAPSE] * dh <= 150.0):
        return air(P, h, gamma)
    # Estrin's grouping (short chains); the first dropped terms, at the bounds: e^5/120 < 1e-17
    # (absolute, beside sin g0 ~ 1), e^6/720 < 2e-21, x^4/24 < 5e-18, 35/128 eta^4 < 3e-17
    e2 = e * e
    cos_e = (1.0 - 0.5 * e2) + (e2 * e2) * (1.0 / 24.0)
    sin_e = e - e * e2 * (1.0 / 6.0)
    x2 = x * x
    exp_x = (1.0 + x) + x2 * (0.5 + x * (1.0 / 6.0))
    eta2 = eta * eta
    rsqrt_1eta = (1.0 - 0.5 * eta) + eta2 * (0.375 - 0.3125 * eta)
    return rho0 * exp_x, a0 * rsqrt_1eta, s0 * cos_e + c0 * sin_e, c0 * cos_e - s0 * sin_e


# The first stage's air() carried from step to step as well (stage_air off the last step's point,
# whose increments are one step's: ~1e-3 rad at most in Case II), and from libm again every
# AIR_RESYNC steps: the carried values drift by a few ulp a step, ~1e-15 at the resync.
AIR_RESYNC = 8


@njit(cache=True, inline="always")
def base_air(P, k, base, h0, g0, h, gamma):
    """air(P, h, gamma) at plant step k: from libm every AIR_RESYNC steps, else off ``base`` (air at
    the point (h0, g0) of step k - 1)."""
    if k % AIR_RESYNC == 0:
        return air(P, h, gamma)
    return stage_air(P, base, h0, g0, h, gamma)


@njit(cache=True, inline="always")
def derivative(P, d, x, n_yc, ax):
    """dx/dt of eqs. (1)-(3) with the CAS and the speed hold; ``d`` the disturbances at this t,
    ``ax`` air() at this x (or stage_air)."""
    v, alpha, gamma, q, h, z, thrust, ev = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    rho, inv_a, sg, cg = ax
    m, g = P[M_KG], P[G]
    inv_v = 1.0 / v  # beside the density and coefficient chain
    mach = v * inv_a
    de = elevator(P, alpha, q, z)
    qbar_s = (0.5 * P[S_M2]) * (rho * (v * v))
    # eq. (3): the terms without Mach first (known early), the Mach ones last
    a2, ade = alpha * alpha, alpha * de
    cl = ((P[CL0] + P[CL_A] * alpha) + (P[CL_DE] * de + (P[CL_A2] * a2 + P[CL_ADE] * ade))
          + mach * (P[CL_MA] + (P[CL_MAA] * alpha + P[CL_MADE] * de)))
    cd = ((P[CD0] + P[CD_A] * alpha) + P[CD_DE] * de
          + mach * ((P[CD_MA] + P[CD_MA2] * mach) + (P[CD_MAA] * alpha + P[CD_MADE] * de)))
    cm = ((P[CM0] + P[CM_A] * alpha) + (P[CM_DE] * de + (P[CM_A2] * a2 + P[CM_ADE] * ade))
          + mach * (P[CM_MAA] * alpha + P[CM_MADE] * de))
    lift = qbar_s * cl
    drag = qbar_s * cd
    l_mv = lift * (inv_v * (1.0 / m))
    n_y = lift * (1.0 / P[MG])
    v_dot = (thrust - drag) * (1.0 / m) - g * sg
    g_cg_v = (g * cg) * inv_v
    alpha_dot = (q + g_cg_v) - l_mv
    gamma_dot = l_mv - g_cg_v
    q_dot = qbar_s * cm * (P[CBAR_M] / P[IYY])
    if P[USE_D] != 0.0:
        v_dot += d[0]
        alpha_dot += d[1]
        gamma_dot += d[2]
        q_dot += d[3]
        n_y += d[4]
    ev_err = P[V_REF] - v
    thrust_dot = 0.0
    if P[HOLD] != 0.0:
        f_cmd = P[F_TRIM] + m * g * (sg - P[SIN_G_TRIM]) + m * (P[KP] * ev_err + P[KI] * ev)
        f_cmd = 0.0 if f_cmd < 0.0 else P[FMAX] if f_cmd > P[FMAX] else f_cmd
        thrust_dot = (f_cmd - thrust) * (1.0 / P[TAU_E])
    return (v_dot, alpha_dot, gamma_dot, q_dot, v * sg, P[K_NY] * (n_yc - n_y), thrust_dot, ev_err)


@njit(cache=True, inline="always")
def _shifted(x, k, a):
    return (x[0] + a * k[0], x[1] + a * k[1], x[2] + a * k[2], x[3] + a * k[3],
            x[4] + a * k[4], x[5] + a * k[5], x[6] + a * k[6], x[7] + a * k[7])


@njit(cache=True, inline="always")
def rk4_step(P, x, n_yc, h, d_t, d_mid, d_end, base):
    """One classical RK4 step of ``h``, command held (Vehicle.advance(1)); x: an 8-tuple; d_t, d_mid,
    d_end: the disturbances at t, t + h/2 (k2 and k3 share it) and t + h; ``base``: air() at x
    (from libm, or carried: base_air)."""
    hh, h6 = 0.5 * h, h / 6.0
    k1 = derivative(P, d_t, x, n_yc, base)
    x2 = _shifted(x, k1, hh)
    k2 = derivative(P, d_mid, x2, n_yc, stage_air(P, base, x[4], x[2], x2[4], x2[2]))
    x3 = _shifted(x, k2, hh)
    k3 = derivative(P, d_mid, x3, n_yc, stage_air(P, base, x[4], x[2], x3[4], x3[2]))
    x4 = _shifted(x, k3, h)
    k4 = derivative(P, d_end, x4, n_yc, stage_air(P, base, x[4], x[2], x4[4], x4[2]))
    return (x[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            x[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            x[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            x[3] + h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            x[4] + h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
            x[5] + h6 * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
            x[6] + h6 * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
            x[7] + h6 * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7]))


@njit(cache=True, inline="always")
def sample_nonlinear(P, x, n_yc, t, d_ny, out, r):
    """Vehicle.sample() into row ``r`` of ``out`` (VehicleSample's field order); ``d_ny`` the n_y
    disturbance at t."""
    v, alpha, gamma, q, h = x[0], x[1], x[2], x[3], x[4]
    de = elevator(P, alpha, q, x[5])
    rho = P[RHO0] * math.exp(-(h - P[H0]) / P[HS])
    mach = mach_of(P, v, h)
    cl = lift_coefficient(P, alpha, de, mach)
    n_y = 0.5 * rho * (v * v) * P[S_M2] * cl / P[MG]  # outputs(): rho * V**2
    if P[USE_D] != 0.0:
        n_y += d_ny
    out[r, 0], out[r, 1], out[r, 2], out[r, 3], out[r, 4], out[r, 5] = t, v, alpha, gamma, q, h
    out[r, 6], out[r, 7], out[r, 8], out[r, 9], out[r, 10], out[r, 11] = alpha + gamma, n_y, de, x[6], n_yc, mach


@njit(cache=True, inline="always")
def first_order_step(P, x, n_yc, t, h):
    """FirstOrderVehicle.advance(1); x = (gamma, n_y, H, 0, ...)."""
    T, V, g = P[FO_T], P[FO_V], P[G]
    e = math.exp(-h / T)
    gamma, n_y, alt = x[0], x[1], x[2]
    n_new = n_yc + (n_y - n_yc) * e
    n_mid = 0.5 * (n_y + n_new)
    g_mid = gamma + 0.5 * h * g * (n_y - math.cos(gamma)) / V
    gamma = gamma + h * (g * (n_mid - math.cos(g_mid)) / V + P[FO_AMP] * math.sin(P[FO_W] * (t + 0.5 * h)))
    alt = alt + h * V * math.sin(g_mid)
    return (gamma, n_new, alt, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(cache=True, inline="always")
def sample_first_order(P, x, n_yc, t, out, r):
    V = P[FO_V]
    gamma, n_y = x[0], x[1]
    out[r, 0], out[r, 1], out[r, 2], out[r, 3], out[r, 4], out[r, 5] = (t, V, 0.0, gamma,
                                                                        P[G] * (n_y - math.cos(gamma)) / V, x[2])
    out[r, 6], out[r, 7], out[r, 8], out[r, 9], out[r, 10], out[r, 11] = gamma, n_y, 0.0, 0.0, n_yc, 0.0
