"""The plants as numba kernels: the equations of vehicle/model.py (``make_dynamics``'s ``f``,
``outputs``), vehicle/vehicle.py (RK4, ``sample``) and vehicle/first_order.py on the constants
pack.py reads from the trimmed reference Vehicle.

The nonlinear plant steps in SIMD lanes (``lanes_step``): up to LANES scenarios, one column each
of the array ``W`` (rows below), each line of the RK4 a loop over the columns that the compiler
turns into vector instructions (lanes.py says what that takes). The derivative is eq. (1)-(3)
with the CAS and the speed hold, arranged for a short dependency chain: stages 2-4 take exp /
sqrt / sin / cos off the step's first point (``lanes_stage_air``), the first stage off the last
step's (libm every AIR_RESYNC steps), the d_i are oscillators turned half a step at a time
(``lanes_turn``), divisions by constants are products with reciprocals, the coefficient sums are
trees with the Mach terms last. The first-order plant repeats the reference's operations in its
order, ``sample_nonlinear`` too but for its divisions by constants (products with reciprocals).
Only the round-off differs (tests/sim/test_fast_engine.py: every array within 1e-9 of the
reference).
"""

from __future__ import annotations

import math

from numba import carray, njit

from rps_sim.fast.raw import _data
from rps_sim.fast.layout import (CBAR_M, CD0, CD_A, CD_DE, CD_MA, CD_MA2, CD_MAA, CD_MADE, CL0, CL_A,
                                             CL_A2, CL_ADE, CL_DE, CL_MA, CL_MAA, CL_MADE, CM0, CM_A, CM_A2, CM_ADE,
                                             CM_DE, CM_MAA, CM_MADE, DAA, DAW, DE_LIM, DGA, DGW, DNA, DNW, DQA, DQW,
                                             DVA, DVW, F_TRIM, FMAX, FO_AMP, FO_T, FO_V, FO_W, GR, H0, HOLD, HS,
                                             IYY, K_ALPHA, K_NY, K_Q, KI, KP, LAPSE, M_KG, MG, RHO0, S_M2, SIN_G_TRIM,
                                             T0K, TAU_E, USE_D, V_REF, G, N_PARAMS, N_YC0, X0)


# Multiply-adds fused (FMA: one rounding instead of two, the only fastmath flag): the plant and the
# station faster (docs/performance.md); round-off only (tests/sim/test_fast_engine.py, every array within 1e-9).
FMA = {"contract"}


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


# scenarios a group: two vectors of 4 (fewer lanes cost more a lane-step, more gained nothing;
# docs/performance.md, the fast engine)
LANES = 8

# the rows of W: the parameters (layout.py's indices), then the lanes' plant quantities
R_X = N_PARAMS          # x, 8 rows (model.py's order)
R_XS = R_X + 8          # an RK4 stage's point
R_K1 = R_XS + 8         # the four stages' derivatives, 8 rows each
R_K2 = R_K1 + 8
R_K3 = R_K2 + 8
R_K4 = R_K3 + 8
R_BASE = R_K4 + 8       # air() at x: rho, 1/sqrt(R T), sin gamma, cos gamma
R_AIR = R_BASE + 4      # air() at the stage's point
R_PREV = R_AIR + 4      # h, gamma of the last step's x (where R_BASE was formed)
R_OSC = R_PREV + 2      # the d_i oscillator at t (plant.osc_at's layout, 10 rows)
R_MID = R_OSC + 10      # ... at t + h/2
R_END = R_MID + 10      # ... at t + h
R_HALF = R_END + 10     # its turn by h/2
R_U = R_HALF + 10       # the held command n_yc
R_FLAG = R_U + 1        # 1 where a lane's stage values come from libm
N_ROWS = R_FLAG + 1



@njit(cache=True, inline="always")
def init_lanes(P, W, dt):
    """W's rows for a group of scenarios P ([n <= LANES, N_PARAMS]): each lane's parameters, the
    initial state, the trim command and the oscillator's half-step turn (the lanes past n: copies of
    the first scenario); the d_i amplitudes zeroed where a scenario has none (x + 0.0 is x). The
    oscillator itself (R_OSC) is the caller's: osc_at at the run's first step."""
    n = P.shape[0]
    for j in range(LANES):
        p = P[j if j < n else 0]
        for r in range(N_PARAMS):
            W[r, j] = p[r]
        for i in range(8):
            W[R_X + i, j] = p[X0 + i]
        W[R_U, j] = p[N_YC0]
        if p[USE_D] == 0.0:
            W[DVA, j], W[DAA, j], W[DGA, j], W[DQA, j], W[DNA, j] = 0.0, 0.0, 0.0, 0.0, 0.0
        half = osc_at(p, 0.5 * dt)
        for i in range(10):
            W[R_HALF + i, j] = half[i]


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


# Beyond these the stage values come from libm (lanes_stage_air); inside, the truncated series' first
# dropped terms are below a tenth of the double's 1.1e-16 (in a step of Case II the increments
# are ~1e-4 rad, ~1e-6 and ~1e-7).
NEAR_GAMMA, NEAR_EXP, NEAR_TEMP = 1e-3, 1e-4, 1e-4


# The first stage's air() carried from step to step as well (off the last step's point,
# whose increments are one step's: ~1e-3 rad at most in Case II), and from libm again every
# AIR_RESYNC steps: the carried values drift by a few ulp a step, ~1e-15 at the resync.
AIR_RESYNC = 8


@njit(cache=True, inline="always", error_model="numpy")
def lanes_derivative(W, rx, rk, ra, ro):
    """dx/dt of eqs. (1)-(3) with the CAS and the speed hold for every lane: x at rows rx, air() at
    ra (rho, 1/sqrt(R T), sin gamma, cos gamma), the d_i oscillator at ro, into rows rk."""
    for l1 in range(LANES):
        v, alpha, q, z, thrust, ev = (W[rx, l1], W[rx + 1, l1], W[rx + 3, l1], W[rx + 5, l1], W[rx + 6, l1],
                                      W[rx + 7, l1])
        rho, inv_a, sg, cg = W[ra, l1], W[ra + 1, l1], W[ra + 2, l1], W[ra + 3, l1]
        m, g = W[M_KG, l1], W[G, l1]
        inv_v = 1.0 / v
        mach = v * inv_a
        de = W[K_Q, l1] * (W[K_ALPHA, l1] * (z - alpha) - q)
        lim = W[DE_LIM, l1]
        de = lim if de > lim else -lim if de < -lim else de
        qbar_s = (0.5 * W[S_M2, l1]) * (rho * (v * v))
        a2, ade = alpha * alpha, alpha * de
        cl = ((W[CL0, l1] + W[CL_A, l1] * alpha) + (W[CL_DE, l1] * de + (W[CL_A2, l1] * a2 + W[CL_ADE, l1] * ade))
              + mach * (W[CL_MA, l1] + (W[CL_MAA, l1] * alpha + W[CL_MADE, l1] * de)))
        cd = ((W[CD0, l1] + W[CD_A, l1] * alpha) + W[CD_DE, l1] * de
              + mach * ((W[CD_MA, l1] + W[CD_MA2, l1] * mach) + (W[CD_MAA, l1] * alpha + W[CD_MADE, l1] * de)))
        cm = ((W[CM0, l1] + W[CM_A, l1] * alpha) + (W[CM_DE, l1] * de + (W[CM_A2, l1] * a2 + W[CM_ADE, l1] * ade))
              + mach * (W[CM_MAA, l1] * alpha + W[CM_MADE, l1] * de))
        lift = qbar_s * cl
        drag = qbar_s * cd
        l_mv = lift * (inv_v * (1.0 / m))
        n_y = lift * (1.0 / W[MG, l1])
        g_cg_v = (g * cg) * inv_v
        # the disturbances: W's amplitudes are zero where the scenario has none (x + 0.0 is x)
        ev_err = W[V_REF, l1] - v
        f_cmd = W[F_TRIM, l1] + m * g * (sg - W[SIN_G_TRIM, l1]) + m * (W[KP, l1] * ev_err + W[KI, l1] * ev)
        fmax = W[FMAX, l1]
        f_cmd = 0.0 if f_cmd < 0.0 else fmax if f_cmd > fmax else f_cmd
        thrust_dot = (f_cmd - thrust) * (1.0 / W[TAU_E, l1])
        W[rk, l1] = ((thrust - drag) * (1.0 / m) - g * sg) + W[DVA, l1] * W[ro, l1]
        W[rk + 1, l1] = ((q + g_cg_v) - l_mv) + W[DAA, l1] * W[ro + 1, l1]
        W[rk + 2, l1] = (l_mv - g_cg_v) + W[DGA, l1] * W[ro + 2, l1]
        W[rk + 3, l1] = qbar_s * cm * (W[CBAR_M, l1] / W[IYY, l1]) + W[DQA, l1] * W[ro + 3, l1]
        W[rk + 4, l1] = v * sg
        W[rk + 5, l1] = W[K_NY, l1] * (W[R_U, l1] - (n_y + W[DNA, l1] * W[ro + 4, l1]))
        W[rk + 6, l1] = thrust_dot if W[HOLD, l1] != 0.0 else 0.0
        W[rk + 7, l1] = ev_err


@njit(cache=True, inline="always", error_model="numpy")
def lanes_shift(W, rs, rx, rk, a):
    """x + a k for every lane, into rows rs."""
    for l2 in range(LANES):
        for i2 in range(8):
            W[rs + i2, l2] = W[rx + i2, l2] + a * W[rk + i2, l2]


@njit(cache=True, inline="always", error_model="numpy")
def lanes_stage_air(W, rs, ra):
    """air() at the point at rows rs for every lane, off R_BASE (air() at R_PREV, the step's first
    point) by the addition theorems (sin(g0 + e) = sin g0 cos e + cos g0 sin e, exp(a + e) =
    exp(a) exp(e), 1/sqrt(T + e) = (1/sqrt(T)) (1 + e/T)^(-1/2)) with the small increment's series
    (Estrin's grouping: short chains; the first dropped terms, at the NEAR_ bounds: e^5/120 < 1e-17
    beside sin g0 ~ 1, e^6/720 < 2e-21, x^4/24 < 5e-18, 35/128 eta^4 < 3e-17), into rows ra. R_FLAG
    is set where the increment is not small or the temperature law switches branch: those lanes
    take libm's values (lanes_fix). The values differ from libm's by round-off (a few ulp); with
    the carried first stage, libm forms one exp/sqrt/sin/cos set in 32 of those a step evaluates.
    Returns how many lanes need libm."""
    n_bad = 0
    for l3 in range(LANES):
        h0, g0, h = W[R_PREV, l3], W[R_PREV + 1, l3], W[rs + 4, l3]
        e = W[rs + 2, l3] - g0
        dh = h - h0
        lapse = W[LAPSE, l3]
        x = dh * (-1.0 / W[HS, l3])
        t0 = W[T0K, l3] - lapse * h0
        eta = dh * (-lapse / t0)
        bad = ((abs(e) > NEAR_GAMMA) | (abs(x) > NEAR_EXP) | (abs(eta) > NEAR_TEMP) | (h0 >= 11000.0)
               | (h >= 11000.0) | (t0 <= 150.0) | (t0 - lapse * dh <= 150.0))
        e2 = e * e
        cos_e = (1.0 - 0.5 * e2) + (e2 * e2) * (1.0 / 24.0)
        sin_e = e - e * e2 * (1.0 / 6.0)
        x2 = x * x
        exp_x = (1.0 + x) + x2 * (0.5 + x * (1.0 / 6.0))
        eta2 = eta * eta
        rsqrt_1eta = (1.0 - 0.5 * eta) + eta2 * (0.375 - 0.3125 * eta)
        s0, c0 = W[R_BASE + 2, l3], W[R_BASE + 3, l3]
        W[ra, l3] = W[R_BASE, l3] * exp_x
        W[ra + 1, l3] = W[R_BASE + 1, l3] * rsqrt_1eta
        W[ra + 2, l3] = s0 * cos_e + c0 * sin_e
        W[ra + 3, l3] = c0 * cos_e - s0 * sin_e
        W[R_FLAG, l3] = 1.0 if bad else 0.0
        n_bad += 1 if bad else 0
    return n_bad


@njit(cache=True, inline="always", error_model="numpy")
def lane_air(W, lane, h, gamma, ra):
    """air() from libm for one lane at (h, gamma), into rows ra."""
    temp_k = W[T0K, lane] - W[LAPSE, lane] * (h if h < 11000.0 else 11000.0)
    W[ra, lane] = W[RHO0, lane] * math.exp(-(h - W[H0, lane]) / W[HS, lane])
    W[ra + 1, lane] = 1.0 / math.sqrt(W[GR, lane] * (temp_k if temp_k > 150.0 else 150.0))
    W[ra + 2, lane] = math.sin(gamma)
    W[ra + 3, lane] = math.cos(gamma)


@njit(cache=True, inline="always", error_model="numpy")
def lanes_fix(W, n_bad, rs, ra):
    """libm's air() for the lanes lanes_stage_air flagged."""
    if n_bad != 0:
        for l4 in range(LANES):
            if W[R_FLAG, l4] != 0.0:
                lane_air(W, l4, W[rs + 4, l4], W[rs + 2, l4], ra)


@njit(cache=True, inline="always", error_model="numpy")
def lanes_turn(W, ro, rn):
    """The d_i oscillator at rows ro (osc_at's layout) turned by the angles at R_HALF for every lane
    (the addition theorem: two products and a sum a component), into rows rn."""
    for l5 in range(LANES):
        for i5 in range(5):
            s, c, rs_, rc = W[ro + i5, l5], W[ro + 5 + i5, l5], W[R_HALF + i5, l5], W[R_HALF + 5 + i5, l5]
            W[rn + i5, l5] = s * rc + c * rs_
            W[rn + 5 + i5, l5] = c * rc - s * rs_


@njit(cache=True, fastmath=FMA, error_model="numpy")
def lanes_step(W_, k, h):
    """One RK4 step of h (plant step k) for every lane (Vehicle.advance(1), the command held). A
    function of its own, not inlined into the kernel by numba: numba's inlining, not LLVM, was most
    of the kernel's compile time (106 s with this and the station in one body, 38 s apart); ``W``
    made a carray of constant shape, so that the compiler tells its rows apart."""
    W = carray(_data(W_), (N_ROWS, LANES))
    hh, h6 = 0.5 * h, h / 6.0
    if k % AIR_RESYNC == 0:  # the first stage's air(): from libm, else carried off the last step
        for l6 in range(LANES):
            lane_air(W, l6, W[R_X + 4, l6], W[R_X + 2, l6], R_BASE)
    else:
        lanes_fix(W, lanes_stage_air(W, R_X, R_BASE), R_X, R_BASE)
    for l7 in range(LANES):
        W[R_PREV, l7], W[R_PREV + 1, l7] = W[R_X + 4, l7], W[R_X + 2, l7]
    lanes_turn(W, R_OSC, R_MID)
    lanes_turn(W, R_MID, R_END)
    lanes_derivative(W, R_X, R_K1, R_BASE, R_OSC)
    lanes_shift(W, R_XS, R_X, R_K1, hh)
    lanes_fix(W, lanes_stage_air(W, R_XS, R_AIR), R_XS, R_AIR)
    lanes_derivative(W, R_XS, R_K2, R_AIR, R_MID)
    lanes_shift(W, R_XS, R_X, R_K2, hh)
    lanes_fix(W, lanes_stage_air(W, R_XS, R_AIR), R_XS, R_AIR)
    lanes_derivative(W, R_XS, R_K3, R_AIR, R_MID)
    lanes_shift(W, R_XS, R_X, R_K3, h)
    lanes_fix(W, lanes_stage_air(W, R_XS, R_AIR), R_XS, R_AIR)
    lanes_derivative(W, R_XS, R_K4, R_AIR, R_END)
    for l8 in range(LANES):
        for i8 in range(8):
            W[R_X + i8, l8] = W[R_X + i8, l8] + h6 * (W[R_K1 + i8, l8] + 2.0 * W[R_K2 + i8, l8]
                                                      + 2.0 * W[R_K3 + i8, l8] + W[R_K4 + i8, l8])
        for j8 in range(10):
            W[R_OSC + j8, l8] = W[R_END + j8, l8]


@njit(cache=True, inline="always")
def sample_nonlinear(P, x, n_yc, t, d_ny, out, r):
    """Vehicle.sample() into row ``r`` of ``out`` (VehicleSample's field order); ``d_ny`` the n_y
    disturbance at t. The divisions by constants are products with their reciprocals, which are
    formed beside the chain instead of at its end (a sample's chain: exp, sqrt and two divisions)."""
    v, alpha, gamma, q, h = x[0], x[1], x[2], x[3], x[4]
    de = elevator(P, alpha, q, x[5])
    rho = P[RHO0] * math.exp((h - P[H0]) * (-1.0 / P[HS]))
    mach = mach_of(P, v, h)
    cl = lift_coefficient(P, alpha, de, mach)
    n_y = (0.5 * rho * (v * v) * P[S_M2]) * (cl * (1.0 / P[MG]))  # outputs(): rho * V**2 ... / (m g)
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
