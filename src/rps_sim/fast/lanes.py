"""lockstep.run's loop as one numba kernel, for up to LANES scenarios at once: the same order within
an instant (sample into the downlink; on a control tick, deliveries, Station.tick, the truth sample
and the envelope check; uplink deliveries; one plant step), the links read from their delivery
schedules. ``single_run.run`` gives it one scenario, ``run_batch`` groups of LANES.

The scenarios of a group share the plant and station rates and the run's length (their
parameters, links and uncertainties differ), so their plants step at the same instants: one RK4
step advances all of them in SIMD lanes (plant.lanes_step; the first-order plant, cheap, steps
lane by lane). The rest of an instant runs lane by lane on loop.py's and station.py's functions,
and is skipped where it has nothing to do (no sample, no tick, no command due: 4 instants in 5 of
Case II). A telemetry sample taken at a control tick is the truth sample of that instant (the same
numbers, computed once).
A lone scenario pays for all LANES (the lanes past the group's scenarios, and those whose run has
stopped, keep integrating and are not read): that keeps one implementation of the plant, and a
scenario's numbers the same bits alone or in any group, in any lane (the vector code's
multiply-adds fuse differently from scalar code's, so a scalar RK4 beside it differed in the last
bit, and a campaign's table with its batch size).

What makes numba's loop vectorizer take a lane loop (each tried: any one of them missing keeps it
scalar): one array ``W`` of constant shape for every lane quantity (local, or a carray of constant
shape: separate arrays or a runtime shape need alias checks the vectorizer refuses); conditional
expressions, not min/max; ``error_model="numpy"`` (Python's division-by-zero check is an exit
from the loop); a loop variable of its own in each loop; integer, not float, reductions.

tests/sim/test_fast_engine.py holds every lane of a group and every lone run to the reference
lockstep.run within 1e-9.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rps_gcs.pilot.model import PilotGains
from rps_sim.fast.layout import (DT, EPS, MEASURED, N_STEPS, PILOT, PLANT_FIRST_ORDER, PLANT_KIND, SPT, SPTM,
                                             VEH_HI, VEH_LO)
from rps_sim.fast.history import WIN_SIZE, window_init
from rps_sim.fast.loop import left_envelope, sample, telemetry_sends
from rps_sim.fast.plant import (FMA, LANES, N_ROWS, OSC_RESYNC, R_OSC, R_U, R_X, first_order_step,
                                            init_lanes, lanes_step, osc_at)
from rps_sim.fast.raw import view
from rps_sim.fast.station import N_STATE, ingest, init_station, tick


@njit(cache=True, inline="always")
def _x_of(W, lane):
    return (W[R_X, lane], W[R_X + 1, lane], W[R_X + 2, lane], W[R_X + 3, lane], W[R_X + 4, lane],
            W[R_X + 5, lane], W[R_X + 6, lane], W[R_X + 7, lane])


@njit(cache=True, inline="always")
def _osc_of(W, lane):
    return (W[R_OSC, lane], W[R_OSC + 1, lane], W[R_OSC + 2, lane], W[R_OSC + 3, lane], W[R_OSC + 4, lane],
            W[R_OSC + 5, lane], W[R_OSC + 6, lane], W[R_OSC + 7, lane], W[R_OSC + 8, lane], W[R_OSC + 9, lane])


@njit(cache=True, inline="always")
def first_order_lane(p, W, lane, t, h):
    """FirstOrderVehicle.advance(1) for one lane (scalar: the first-order plant is cheap)."""
    x = first_order_step(p, _x_of(W, lane), W[R_U, lane], t, h)
    for i in range(8):
        W[R_X + i, lane] = x[i]


@njit(cache=True, inline="always")
def _init_lanes(P, W, S, win, work, n_ticks, live, dt):
    """W's rows (plant.init_lanes), the station state, history window and pilot delay line (all
    0, as CrossoverPilot's starts) of each scenario, every scenario live."""
    init_lanes(P, W, dt)
    n = P.shape[0]
    for j in range(LANES):
        if j < n:
            init_station(P[j], S[j])
            window_init(win[j])
            _work_arrays(work[j], n_ticks)[9][:] = 0.0
        live[j] = 1 if j < n else 0


@njit(cache=True, inline="always")
def _resync_osc(P, W, n, t):
    """Every lane's d_i oscillator formed afresh by libm at t (plant.OSC_RESYNC)."""
    for j in range(LANES):
        o = osc_at(P[j if j < n else 0], t)
        for i in range(10):
            W[R_OSC + i, j] = o[i]


@njit(cache=True, inline="always")
def _samples(p, j, W, t_veh, send, control, truth3, nt, row, sent, n_sent):
    """Lane j's samples at this instant: the truth sample on a control tick, the telemetry sample
    when one is sent (on a tick it is the truth sample: the same numbers, computed once)."""
    x, u = _x_of(W, j), W[R_U, j]
    if control:
        sample(p, x, u, t_veh, _osc_of(W, j), truth3[j], nt[j])
    if send and control:
        tr = truth3[j]
        r = nt[j]
        sent[j, n_sent, 0], sent[j, n_sent, 1], sent[j, n_sent, 2] = tr[r, 0], tr[r, 3], tr[r, 7]
    elif send:
        sample(p, x, u, t_veh, _osc_of(W, j), row, 0)
        sent[j, n_sent, 0], sent[j, n_sent, 1], sent[j, n_sent, 2] = row[0, 0], row[0, 3], row[0, 7]


@njit(cache=True, inline="always")
def _work_arrays(wj, n_max):
    """A lane's row of ``work`` (WORK_ROWS * n_max + WORK_EXTRA floats, then the longest pilot delay
    line of the group) as station.tick's ``mem``, (rt, ru, seg_d, seg_u, aim_t, aim_v, sm_tau, sm_x0,
    sm_x1, line): the station's command history (record r is tick r), the predictors' segment
    buffers, the aims and the Smith model's stored states (each one a tick at most), for n_max
    ticks, and the pilot model's delay line (pilot.model.PilotGains.line_len of it read)."""
    return (wj[:n_max + 1], wj[n_max + 1:2 * n_max + 2], wj[2 * n_max + 2:3 * n_max + 5],
            wj[3 * n_max + 5:4 * n_max + 8], wj[4 * n_max + 8:5 * n_max + 9], wj[5 * n_max + 9:6 * n_max + 10],
            wj[6 * n_max + 10:7 * n_max + 11], wj[7 * n_max + 11:8 * n_max + 12], wj[8 * n_max + 12:9 * n_max + 13],
            wj[9 * n_max + 13:])


@njit(cache=True, inline="always")
def _line_floats(P):
    """The longest pilot delay line of the group's scenarios (0 without a pilot model)."""
    n = 0
    for j in range(P.shape[0]):
        n = max(n, int(P[j, PILOT + LINE_LEN]))
    return n


WORK_ROWS, WORK_EXTRA = 9, 13
LINE_LEN = PilotGains._fields.index("line_len")


@njit(cache=True, inline="always")
def _deliver_commands(p, j, t, W, work, n_ticks, up_t, up_p, up_off, ui):
    """Lane j's uplink deliveries by t into its held command; returns its next delivery's time (inf:
    none). The command of tick up_p is read as the station's command history recorded it (ru), the
    same number as its u_lim (ticks3[j, up_p, T_U_G]) a few hundred bytes behind the newest record
    instead of 0.25 s back in the tick rows."""
    ru = _work_arrays(work[j], n_ticks)[1]
    a, b = up_off[j], up_off[j + 1]
    while a + ui[j] < b and up_t[a + ui[j]] <= t + p[EPS]:
        W[R_U, j] = min(max(1.0 + ru[up_p[a + ui[j]]], p[VEH_LO]), p[VEH_HI])
        ui[j] += 1
    return up_t[a + ui[j]] if a + ui[j] < b else np.inf


@njit(cache=True, inline="always")
def _control_tick(p, j, t, S, win, work, sent, ticks3, truth3, down_t, down_p, down_off, pow_all, w_all, step_all,
                  tab_off, down_tm, link_all, link_off, di, nt):
    """Scenario j's control tick at t, its truth sample already in truth3[j, nt[j]]: its downlink
    deliveries (each sample stamped by its vehicle time, or with the measured horizon by the
    station's TIMESYNC-corrected time down_tm), Station.tick (with the measured horizon, on the
    tick's link row, link_all[link_off[j] + tick]); returns the envelope check's stop code."""
    a, b = down_off[j], down_off[j + 1]
    measured = p[MEASURED] != 0.0
    while a + di[j] < b and down_t[a + di[j]] <= t + p[EPS]:
        s = down_p[a + di[j]]
        t_meas = down_tm[a + di[j]] if measured else sent[j, s, 0]
        ingest(S[j], t_meas, down_t[a + di[j]], sent[j, s, 1], sent[j, s, 2])
        di[j] += 1
    ta, tb, tc = tab_off[j, 0], tab_off[j, 1], tab_off[j, 2]
    tabs = (pow_all[ta:ta + tab_off[j, 3]], w_all[tb:tb + tab_off[j, 4]], step_all[tc:tc + tab_off[j, 5]])
    lrow = link_all[link_off[j] + (nt[j] if measured else 0)]
    tick(p, S[j], win[j], _work_arrays(work[j], ticks3.shape[1]), tabs, lrow, t, ticks3[j], nt[j])
    nt[j] += 1
    return left_envelope(p, truth3[j], nt[j] - 1)


@njit(cache=True, nogil=True)
def lanes_kernel(P, up_t, up_p, up_off, down_t, down_p, down_off, pow_all, w_all, step_all, tab_off,
                 down_tm, link_all, link_off, ticks, truth, n_rows, stops):
    """lockstep.run's loop for the group's scenarios i < P.shape[0] <= LANES (one PLANT_KIND, DT,
    N_STEPS, SPT, SPTM), each on its slices of pack.stack's inputs, into ticks[i] and truth[i]
    ([>= n, rows, fields]; rows filled: n_rows[i], stop codes: stops[i])."""
    n, n_ticks = P.shape[0], ticks.shape[1]
    work, sent, row, win, S = (np.empty((n, WORK_ROWS * n_ticks + WORK_EXTRA + _line_floats(P))),
                               np.empty((n, telemetry_sends(P[0]), 3)), np.empty((1, 12)), np.empty((n, WIN_SIZE)),
                               np.empty((n, N_STATE)))
    counters = np.zeros((4, LANES), np.int64)
    lanes_body(P, up_t, up_p, up_off, down_t, down_p, down_off, pow_all, w_all, step_all, tab_off, down_tm, link_all,
               link_off, ticks, truth, n_rows, stops, work, sent, row, win, S, counters)


@njit(cache=True, nogil=True, fastmath=FMA, error_model="numpy")
def lanes_body(P_, up_t_, up_p_, up_off_, down_t_, down_p_, down_off_, pow_all_, w_all_, step_all_, tab_off_,
               down_tm_, link_all_, link_off_, ticks_, truth_, n_rows_, stops_, work_, sent_, row_, win_, S_,
               counters_):
    """lanes_kernel's body on buffers it owns for the call (the body runs on raw.view views of them)."""
    n = P_.shape[0]
    P, up_t, up_p, up_off, down_t, down_p, down_off = (view(P_), view(up_t_), view(up_p_), view(up_off_),
                                                       view(down_t_), view(down_p_), view(down_off_))
    pow_all, w_all, step_all, tab_off = view(pow_all_), view(w_all_), view(step_all_), view(tab_off_)
    down_tm, link_all, link_off = view(down_tm_), view(link_all_), view(link_off_)
    ticks3, truth3, n_rows, stops = view(ticks_), view(truth_), view(n_rows_), view(stops_)
    work, sent, row, win, S = view(work_), view(sent_), view(row_), view(win_), view(S_)
    counters = view(counters_)
    di, ui, nt, live = counters[0], counters[1], counters[2], counters[3]
    W = np.zeros((N_ROWS, LANES))
    dt, n_steps, spt, sptm = P[0, DT], int(P[0, N_STEPS]), int(P[0, SPT]), int(P[0, SPTM])
    n_ticks = ticks3.shape[1]
    _init_lanes(P, W, S, win, work, n_ticks, live, dt)
    stops[:n] = 0
    n_live = n
    n_sent, tm_in, tick_in = 0, 0, 0
    first_order = P[0, PLANT_KIND] == PLANT_FIRST_ORDER
    # an instant with no sample and no tick can only deliver commands: skipped while the earliest
    # next delivery of the live lanes (up_next, kept by the lane loop) is later than t + eps
    eps_max, up_next = np.max(P[:n, EPS]), -np.inf
    for k in range(n_steps + 1):
        t = k * dt
        t_veh = 0.0 + k * dt  # Vehicle.t_s = t0 + steps * dt
        if k % OSC_RESYNC == 0:
            _resync_osc(P, W, n, t_veh)
        send, control = tm_in == 0, tick_in == 0
        busy = send or control or up_next <= t + eps_max
        if busy:
            up_next = np.inf
        for j in range(n if busy else 0):
            if live[j] == 0:
                continue
            p = P[j]
            _samples(p, j, W, t_veh, send, control, truth3, nt, row, sent, n_sent)
            if control:
                stop = _control_tick(p, j, t, S, win, work, sent, ticks3, truth3, down_t, down_p, down_off, pow_all,
                                     w_all, step_all, tab_off, down_tm, link_all, link_off, di, nt)
                if stop:
                    stops[j], live[j] = stop, 0
                    n_live -= 1
                    continue
            up_next = min(up_next, _deliver_commands(p, j, t, W, work, n_ticks, up_t, up_p, up_off, ui))
        if send:
            n_sent += 1
        if n_live == 0:
            break
        if k < n_steps:
            if first_order:
                for j in range(n):
                    first_order_lane(P[j], W, j, t_veh, dt)
            else:
                lanes_step(W, k, dt)
        tm_in = sptm - 1 if send else tm_in - 1
        tick_in = spt - 1 if control else tick_in - 1
    for j in range(n):
        n_rows[j] = nt[j]


@njit(cache=True, nogil=True)
def keep_columns(ticks, truth, n_rows, tick_cols, truth_cols, out, dest):
    """For each lane j < len(dest): its filled rows' tick columns tick_cols, then its truth columns
    truth_cols, into out[dest[j], c, :n_rows[j]] (columns contiguous: what metrics read), a row read once."""
    n_tc = tick_cols.shape[0]
    for j in range(dest.shape[0]):
        i = dest[j]
        for r in range(n_rows[j]):
            for c in range(n_tc):
                out[i, c, r] = ticks[j, r, tick_cols[c]]
            for c in range(truth_cols.shape[0]):
                out[i, n_tc + c, r] = truth[j, r, truth_cols[c]]
