"""The closed loop for LANES scenarios at once, the plant in SIMD lanes: the batch's kernel.

The scenarios of a lane group share the plant and station rates and the run's length (only their
parameters, links and uncertainties differ), so their plants step at the same instants: one RK4
step advances all of them, each line of plant.py's equations a loop over the lanes that the
compiler turns into vector instructions (4 doubles an instruction here; the scalar RK4 is a chain
of dependent operations whose latency, not the core's width, sets its speed). The rest of an
instant (telemetry samples, deliveries, Station.tick, the truth sample, the envelope check) runs
lane by lane on loop.py's and station.py's functions, unchanged. Lanes past the group's scenarios,
and lanes whose run has stopped, keep integrating and are not read.

What makes numba's loop vectorizer take a lane loop (each tried: any one of them keeps it scalar):
one local array ``W`` of constant shape for every lane quantity (rows, below; separate arrays or
arguments need run-time alias checks the vectorizer refuses); conditional expressions, not
min/max; ``error_model="numpy"`` (Python's division-by-zero check is an exit from the loop); a
loop variable of its own in each loop; integer, not float, reductions.

The numbers are plant.py's: the same formulas, the same libm resyncs (AIR_RESYNC, OSC_RESYNC),
the stage values off the step's first point where the increments are small and from libm where a
lane's are not (a scalar pass over that lane). The vector code fuses multiply-adds where the
scalar code may not, so a lane's run differs from closed_loop's by round-off
(tests/sim/test_fast_engine.py holds every lane to the reference lockstep.run within 1e-9).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rps_vehicle_emu.sim.fast.layout import (CBAR_M, CD0, CD_A, CD_DE, CD_MA, CD_MA2, CD_MAA, CD_MADE, CL0, CL_A,
                                             CL_A2, CL_ADE, CL_DE, CL_MA, CL_MAA, CL_MADE, CM0, CM_A, CM_A2, CM_ADE,
                                             CM_DE, CM_MAA, CM_MADE, DAA, DE_LIM, DGA, DNA, DNW, DQA, DT, DVA, DVW,
                                             DAW, DGW, DQW, EPS, F_TRIM, FMAX, G, GR, H0, HOLD, HS, IYY, K_ALPHA, K_NY,
                                             K_Q, KI, KP, LAPSE, M_KG, MG, N_PARAMS, N_STEPS, N_YC0, RHO0, S_M2,
                                             SIN_G_TRIM, SPT, SPTM, T0K, T_U_G, TAU_E, USE_D, V_REF, VEH_HI, VEH_LO,
                                             X0)
from rps_vehicle_emu.sim.fast.history import WIN_SIZE, window_init
from rps_vehicle_emu.sim.fast.loop import FMA, initial_state, left_envelope, sample, telemetry_sends
from rps_vehicle_emu.sim.fast.plant import AIR_RESYNC, NEAR_EXP, NEAR_GAMMA, NEAR_TEMP, OSC_RESYNC, osc_at
from rps_vehicle_emu.sim.fast.raw import view
from rps_vehicle_emu.sim.fast.station import N_STATE, ingest, tick

LANES = 8  # scenarios a group: two vectors of 4 (8: 41-44 ns a lane-step, 4: 69, 16: 41; scalar RK4 105-135)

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


@njit(cache=True, inline="always", error_model="numpy")
def lanes_derivative(W, rx, rk, ra, ro):
    """plant.derivative for every lane: x at rows rx, air() at ra, the oscillator at ro, into rk."""
    for l1 in range(LANES):
        v, alpha, q, z, thrust, ev = W[rx, l1], W[rx + 1, l1], W[rx + 3, l1], W[rx + 5, l1], W[rx + 6, l1], W[rx + 7, l1]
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
    """plant.stage_air for every lane: air() at the point at rows rs off R_BASE (formed at R_PREV),
    into rows ra; R_FLAG set where the increment is not small (those lanes need libm: lanes_fix).
    Returns how many lanes need it."""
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
    """plant.air (libm) for one lane, into rows ra."""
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
    """plant.osc_turn for every lane: the oscillator at rows ro turned by R_HALF, into rows rn."""
    for l5 in range(LANES):
        for i5 in range(5):
            s, c, rs_, rc = W[ro + i5, l5], W[ro + 5 + i5, l5], W[R_HALF + i5, l5], W[R_HALF + 5 + i5, l5]
            W[rn + i5, l5] = s * rc + c * rs_
            W[rn + 5 + i5, l5] = c * rc - s * rs_


@njit(cache=True, inline="always", error_model="numpy")
def lanes_step(W, k, h):
    """loop.advance (the nonlinear plant) for every lane: plant step k of h."""
    hh, h6 = 0.5 * h, h / 6.0
    if k % AIR_RESYNC == 0:  # plant.base_air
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
def _x_of(W, lane):
    return (W[R_X, lane], W[R_X + 1, lane], W[R_X + 2, lane], W[R_X + 3, lane], W[R_X + 4, lane],
            W[R_X + 5, lane], W[R_X + 6, lane], W[R_X + 7, lane])


@njit(cache=True, inline="always")
def _osc_of(W, lane):
    return (W[R_OSC, lane], W[R_OSC + 1, lane], W[R_OSC + 2, lane], W[R_OSC + 3, lane], W[R_OSC + 4, lane],
            W[R_OSC + 5, lane], W[R_OSC + 6, lane], W[R_OSC + 7, lane], W[R_OSC + 8, lane], W[R_OSC + 9, lane])


@njit(cache=True, nogil=True)
def lanes_kernel(P, up_t, up_p, up_off, down_t, down_p, down_off, pow_all, w_all, step_all, tab_off,
                 ticks, truth, n_rows, stops):
    """loop.closed_loop for the group's scenarios i < P.shape[0] <= LANES (the nonlinear plant; the
    same DT, N_STEPS, SPT, SPTM), each on its slices of batch._stack's inputs, into ticks[i] and
    truth[i] ([LANES, rows, fields]; rows filled: n_rows[i], stop codes: stops[i])."""
    n_ticks = ticks.shape[1]
    work, sent, row, win, S = (np.empty((LANES, 4 * n_ticks + 8)), np.empty((LANES, telemetry_sends(P[0]), 3)),
                               np.empty((1, 12)), np.empty((LANES, WIN_SIZE)), np.empty((LANES, N_STATE)))
    counters = np.zeros((4, LANES), np.int64)
    lanes_body(P, up_t, up_p, up_off, down_t, down_p, down_off, pow_all, w_all, step_all, tab_off, ticks, truth,
               n_rows, stops, work, sent, row, win, S, counters)


@njit(cache=True, nogil=True, fastmath=FMA, error_model="numpy")
def lanes_body(P_, up_t_, up_p_, up_off_, down_t_, down_p_, down_off_, pow_all_, w_all_, step_all_, tab_off_,
               ticks_, truth_, n_rows_, stops_, work_, sent_, row_, win_, S_, counters_):
    """lanes_kernel's body on buffers it owns for the call (the body runs on raw.view views of them)."""
    n = P_.shape[0]
    P, up_t, up_p, up_off, down_t, down_p, down_off = (view(P_), view(up_t_), view(up_p_), view(up_off_),
                                                       view(down_t_), view(down_p_), view(down_off_))
    pow_all, w_all, step_all, tab_off = view(pow_all_), view(w_all_), view(step_all_), view(tab_off_)
    ticks3, truth3, n_rows, stops = view(ticks_), view(truth_), view(n_rows_), view(stops_)
    work, sent, row, win, S = view(work_), view(sent_), view(row_), view(win_), view(S_)
    counters = view(counters_)
    di, ui, nt, live = counters[0], counters[1], counters[2], counters[3]
    n_max = ticks3.shape[1]
    W = np.zeros((N_ROWS, LANES))
    dt, n_steps, spt, sptm = P[0, DT], int(P[0, N_STEPS]), int(P[0, SPT]), int(P[0, SPTM])
    for j in range(LANES):
        p = P[j if j < n else 0]
        for r in range(N_PARAMS):
            W[r, j] = p[r]
        x = initial_state(p, S[j])
        for i in range(8):
            W[R_X + i, j] = x[i]
        W[R_U, j] = p[N_YC0]
        if p[USE_D] == 0.0:
            W[DVA, j], W[DAA, j], W[DGA, j], W[DQA, j], W[DNA, j] = 0.0, 0.0, 0.0, 0.0, 0.0
        half = osc_at(p, 0.5 * dt)
        for i in range(10):
            W[R_HALF + i, j] = half[i]
        window_init(win[j])
        live[j] = 1 if j < n else 0
    stops[:] = 0
    n_live = n
    n_sent, tm_in, tick_in = 0, 0, 0
    for k in range(n_steps + 1):
        t = k * dt
        t_veh = 0.0 + k * dt  # Vehicle.t_s = t0 + steps * dt
        if k % OSC_RESYNC == 0:
            for j in range(LANES):
                o = osc_at(P[j if j < n else 0], t_veh)
                for i in range(10):
                    W[R_OSC + i, j] = o[i]
        send, control = tm_in == 0, tick_in == 0
        for j in range(n):
            if live[j] == 0:
                continue
            p = P[j]
            x, u = _x_of(W, j), W[R_U, j]
            if send:
                sample(p, x, u, t_veh, _osc_of(W, j), row, 0)
                sent[j, n_sent, 0], sent[j, n_sent, 1], sent[j, n_sent, 2] = row[0, 0], row[0, 3], row[0, 7]
            if control:
                a, b = down_off[j], down_off[j + 1]
                while a + di[j] < b and down_t[a + di[j]] <= t + p[EPS]:
                    s = down_p[a + di[j]]
                    ingest(S[j], sent[j, s, 0], down_t[a + di[j]], sent[j, s, 1], sent[j, s, 2])
                    di[j] += 1
                wj, tj = work[j], ticks3[j]
                rt, ru = wj[:n_max + 1], wj[n_max + 1:2 * n_max + 2]
                seg_d, seg_u = wj[2 * n_max + 2:3 * n_max + 5], wj[3 * n_max + 5:4 * n_max + 8]
                ta, tb, tc = tab_off[j, 0], tab_off[j, 1], tab_off[j, 2]
                tick(p, S[j], win[j], rt, ru, pow_all[ta:ta + tab_off[j, 3]], w_all[tb:tb + tab_off[j, 4]],
                     step_all[tc:tc + tab_off[j, 5]], seg_d, seg_u, t, tj, nt[j])
                sample(p, x, u, t_veh, _osc_of(W, j), truth3[j], nt[j])
                nt[j] += 1
                stop = left_envelope(p, truth3[j], nt[j] - 1)
                if stop:
                    stops[j], live[j] = stop, 0
                    n_live -= 1
                    continue
            a, b = up_off[j], up_off[j + 1]
            while a + ui[j] < b and up_t[a + ui[j]] <= t + p[EPS]:
                W[R_U, j] = min(max(1.0 + ticks3[j, up_p[a + ui[j]], T_U_G], p[VEH_LO]), p[VEH_HI])
                ui[j] += 1
        if send:
            n_sent += 1
        if n_live == 0:
            break
        if k < n_steps:
            lanes_step(W, k, dt)
        tm_in = sptm - 1 if send else tm_in - 1
        tick_in = spt - 1 if control else tick_in - 1
    for j in range(n):
        n_rows[j] = nt[j]
