"""lockstep.run's loop as one numba kernel: the same order within an instant (sample into the
downlink; on a control tick, deliveries, Station.tick, the truth sample and the envelope check;
uplink deliveries; one plant step), the links read from their delivery schedules.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.np.unsafe.ndarray import to_fixed_tuple

from rps_vehicle_emu.sim.fast.layout import (N_PARAMS, DNA, DT, USE_D, ENV_ALPHA, ENV_GAMMA, ENV_NY, EPS, N_STEPS, N_YC0,
                                             PLANT_FIRST_ORDER, PLANT_KIND, SPT, SPTM, STOP_ENVELOPE, STOP_NAN,
                                             T_U_G, V_MAX, V_MIN, VEH_HI, VEH_LO, X0, SP_LINIT, SP_LMAX, SP_LMIN)
from rps_vehicle_emu.sim.fast.plant import (OSC_RESYNC, base_air, first_order_step, osc_at, osc_d, osc_turn, rk4_step,
                                            sample_first_order, sample_nonlinear)
from rps_vehicle_emu.sim.fast.history import WIN_SIZE, window_init
from rps_vehicle_emu.sim.fast.raw import view
from rps_vehicle_emu.sim.fast.station import ST_INSIDE, ST_LAM, N_STATE, ingest, tick


@njit(cache=True, inline="always")
def left_envelope(P, truth, r):
    """lockstep.left_envelope on truth row r: 0, STOP_NAN or STOP_ENVELOPE."""
    v, alpha, gamma, n_y = truth[r, 1], truth[r, 2], truth[r, 3], truth[r, 7]
    if not (math.isfinite(v) and math.isfinite(alpha) and math.isfinite(gamma) and math.isfinite(n_y)):
        return STOP_NAN
    if abs(gamma) > P[ENV_GAMMA] or abs(alpha) > P[ENV_ALPHA]:
        return STOP_ENVELOPE
    if abs(n_y) > P[ENV_NY] or not P[V_MIN] < v < P[V_MAX]:
        return STOP_ENVELOPE
    return 0


@njit(cache=True, inline="always")
def sample(P, x, n_yc, t, osc, out, r):
    if P[PLANT_KIND] == PLANT_FIRST_ORDER:
        sample_first_order(P, x, n_yc, t, out, r)
    else:
        sample_nonlinear(P, x, n_yc, t, P[DNA] * osc[4], out, r)


@njit(cache=True, inline="always")
def advance(P, k, x, n_yc, t, h, osc, half, air_at):
    """Plant step k from t; ``osc``: the d_i oscillator at t (plant.osc_at), ``half``: its turn by
    h/2; ``air_at``: (air() at the last step's x, that x's H, gamma) (plant.base_air).
    Returns (x, the oscillator at t + h, air_at for the next step)."""
    if P[PLANT_KIND] == PLANT_FIRST_ORDER:
        return first_order_step(P, x, n_yc, t, h), osc, air_at
    base = base_air(P, k, air_at[0], air_at[1], air_at[2], x[4], x[2])
    if P[USE_D] == 0.0:
        z = (0.0, 0.0, 0.0, 0.0, 0.0)
        return rk4_step(P, x, n_yc, h, z, z, z, base), osc, (base, x[4], x[2])
    mid = osc_turn(osc, half)
    end = osc_turn(mid, half)
    return rk4_step(P, x, n_yc, h, osc_d(P, osc), osc_d(P, mid), osc_d(P, end), base), end, (base, x[4], x[2])


@njit(cache=True, inline="always")
def initial_state(P, S):
    """Fill the station state S; returns the plant's initial state."""
    S[:] = 0.0
    S[ST_LAM] = P[SP_LINIT]
    S[ST_INSIDE] = 1.0 if P[SP_LMIN] <= P[SP_LINIT] <= P[SP_LMAX] else 0.0
    return (P[X0], P[X0 + 1], P[X0 + 2], P[X0 + 3], P[X0 + 4], P[X0 + 5], P[X0 + 6], P[X0 + 7])


@njit(cache=True, inline="always")
def telemetry_sends(P):
    """How many telemetry samples a run of P sends (one every SPTM plant steps, step 0 included)."""
    return int(P[N_STEPS]) // int(P[SPTM]) + 1


@njit(cache=True, inline="always")
def loop_buffers(n_ticks, n_sends):
    """loop_body's scratch for runs of up to n_ticks control ticks and n_sends telemetry sends:
    (work: the command history rt, ru and the segment buffers; sent: t_s, gamma, n_y of each send;
    a sample row; the history window; the station state)."""
    return np.empty(4 * n_ticks + 8), np.empty((n_sends, 3)), np.empty((1, 12)), np.empty(WIN_SIZE), np.empty(N_STATE)


@njit(cache=True)
def closed_loop(P, up_t, up_p, down_t, down_p, run_pow, run_w, step_tab, ticks, truth):
    """Fill ``ticks``/``truth`` (one row per control tick); returns (rows filled, stop code)."""
    work, sent, row, win, S = loop_buffers(ticks.shape[0], telemetry_sends(P))
    return loop_body(P, up_t, up_p, down_t, down_p, run_pow, run_w, step_tab, ticks, truth, work, sent, row, win, S)


# Multiply-adds fused (FMA: one rounding instead of two, the only fastmath flag): the RK4 step and the
# station ~16 % faster; round-off only (tests/sim/test_fast_engine.py, every array within 1e-9).
FMA = {"contract"}


@njit(cache=True, fastmath=FMA)
def loop_body(P_arr, up_t_, up_p_, down_t_, down_p_, run_pow_, run_w_, step_tab_, ticks_, truth_, work_,
          sent_, row_, win_, S_):
    """closed_loop's body on buffers the caller owns (loop_buffers; the caller holds them for the
    call: the body runs on raw.view views of them); run_batch reuses one set for a whole chunk."""
    P = to_fixed_tuple(P_arr, N_PARAMS)  # a tuple: numba counts references on an array at every call
    up_t, up_p, down_t, down_p = view(up_t_), view(up_p_), view(down_t_), view(down_p_)
    run_pow, run_w, step_tab = view(run_pow_), view(run_w_), view(step_tab_)
    ticks, truth, work, sent, row, win, S = (view(ticks_), view(truth_), view(work_), view(sent_), view(row_),
                                             view(win_), view(S_))
    dt, n_steps, spt, sptm = P[DT], int(P[N_STEPS]), int(P[SPT]), int(P[SPTM])
    x = initial_state(P, S)
    n_yc = P[N_YC0]
    n_ticks = ticks.shape[0]
    rt, ru = work[:n_ticks + 1], work[n_ticks + 1:2 * n_ticks + 2]
    seg_d, seg_u = work[2 * n_ticks + 2:3 * n_ticks + 5], work[3 * n_ticks + 5:4 * n_ticks + 8]
    window_init(win)
    n_sent, nt, di, ui, stop = 0, 0, 0, 0, 0
    tm_in, tick_in = 0, 0  # steps to the next telemetry send and control tick (k % sptm, k % spt)
    half = osc_at(P, 0.5 * dt)  # the d_i oscillator's turn by half a step
    osc = half
    air_at = ((1.0, 1.0, 0.0, 1.0), x[4], x[2])  # a placeholder: step 0 forms air() from libm
    for k in range(n_steps + 1):
        t = k * dt
        t_veh = 0.0 + k * dt  # Vehicle.t_s = t0 + steps * dt
        if k % OSC_RESYNC == 0 and P[USE_D] != 0.0:
            osc = osc_at(P, t_veh)
        if tm_in == 0:
            tm_in = sptm
            sample(P, x, n_yc, t_veh, osc, row, 0)
            sent[n_sent, 0], sent[n_sent, 1], sent[n_sent, 2] = row[0, 0], row[0, 3], row[0, 7]
            n_sent += 1
        if tick_in == 0:
            tick_in = spt
            while di < down_t.shape[0] and down_t[di] <= t + P[EPS]:
                i = down_p[di]
                ingest(S, sent[i, 0], down_t[di], sent[i, 1], sent[i, 2])
                di += 1
            tick(P, S, win, rt, ru, run_pow, run_w, step_tab, seg_d, seg_u, t, ticks, nt)
            sample(P, x, n_yc, t_veh, osc, truth, nt)
            nt += 1
            stop = left_envelope(P, truth, nt - 1)
            if stop:
                break
        while ui < up_t.shape[0] and up_t[ui] <= t + P[EPS]:
            n_yc = min(max(1.0 + ticks[up_p[ui], T_U_G], P[VEH_LO]), P[VEH_HI])
            ui += 1
        if k < n_steps:
            x, osc, air_at = advance(P, k, x, n_yc, t_veh, dt, osc, half, air_at)
        tm_in -= 1
        tick_in -= 1
    return nt, stop

