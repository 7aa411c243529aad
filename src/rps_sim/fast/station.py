"""Station.tick as a numba kernel, in Station.tick's order: profile, prefilter and its preview, the
latest telemetry (its age known or measured), the predictor (paper, history, none, smith, filtered
smith) and the controllers (spasm, lqr, dsmc, direct). The laws are rps_gcs's own step functions
(laws.py), on the gains pack.py reads from a Station; this file holds only the tick's sequence and
the telemetry's age.

With ``predictor.kind = "paper_implicit"`` the command is Station._implicit's fixed point, solved by
rps_gcs.prediction.implicit's fixed_point_next (compiled), each trial a call of the law's step whose
new state is dropped (the laws are step functions on immutable state).

The station's mutable state is the float64 vector ``S`` (layout.STATE) plus ``mem``, the arrays
(rt, ru, seg_d, seg_u, aim_t, aim_v, sm_tau, sm_x0, sm_x1, line): the command history (history.py), the
predictors' segment buffers, the aims (control.aims.Aims: what each tick aimed at, by when its command
acts), the Smith model's stored states (smith.py) and the pilot model's delay line (a ring),
each physical array never shifted, the kept part from an index in S on.

With ``pilot.source = "model"`` the tick is lockstep.station_step's: the crossover pilot
(rps_gcs.pilot.model's crossover_step, compiled) flies the profile as its task looking at what the
previous tick displayed, and its stick is the station's gamma command, or with controller
``direct`` the n_yc the station sends.
"""

from __future__ import annotations

import math

from numba import njit

from rps_gcs.prediction.implicit import IMPLICIT_TOL, SOLVED
from rps_sim.fast import laws
from rps_sim.fast.history import propagate, propagate_window, record, segments, value_at, window_append
from rps_sim.fast.smith import smith_predict
from rps_sim.fast.layout import (AIMS_KEEP, CTRL_DSMC, CTRL_DT, CTRL_KIND, CTRL_LQR, CTRL_SPASM, DOWNLINK_S,
                                 HIST_KEEP, LINK_UP, LINK_USE, MAX_HORIZON, MEASURED, N_STATE, PILOT_KIND,
                                 PILOT_NONE, PILOT_NYC, PRED_HISTORY, PRED_HORIZON, PRED_IMPLICIT, PRED_KIND,
                                 PRED_NONE, PRED_SMITH, PREVIEW, ST_AIM_HEAD, ST_AIM_N, ST_HAS_LATEST, ST_HBASE,
                                 ST_HN, ST_LAST_RAW, ST_LNY, ST_LT_ARR, ST_LT_MEAS, ST_LTHETA, ST_PF0, ST_PF1, ST_PT0,
                                 ST_PT1, ST_SPASM, T_PILOT_TARGET_RAD, T_THETA_DELAYED_RAD, T_THETA_PRED_RAD, U_HI,
                                 U_LO, UPLINK_S, VEH_DELAY)

__all__ = ["N_STATE", "ingest", "init_station", "tick"]


@njit(cache=True, inline="always")
def init_station(P, S):
    """The station state S at the run's start."""
    S[:] = 0.0
    laws.store_spasm_state(S, laws.load_spasm_init(P))
    laws.store_smith_state(S, laws.load_smith_init(P))
    laws.store_pilot_state(S, laws.load_pilot_init(P))


@njit(cache=True, inline="always")
def ingest(S, t_meas, t_arr, theta, n_y):
    """Station.ingest: keep the newest finite sample by vehicle timestamp."""
    if not (math.isfinite(t_meas) and math.isfinite(t_arr) and math.isfinite(theta) and math.isfinite(n_y)):
        return
    if S[ST_HAS_LATEST] != 0.0 and t_meas <= S[ST_LT_MEAS]:
        return
    S[ST_HAS_LATEST], S[ST_LT_MEAS], S[ST_LT_ARR], S[ST_LTHETA], S[ST_LNY] = 1.0, t_meas, t_arr, theta, n_y


@njit(cache=True, inline="always")
def telemetry(P, S, now, use_measured):
    """Station._telemetry: (theta, incremental n_y, age), the age from the sample's own stamp when
    the measured link is used, else the configured downlink plus the time since its arrival."""
    if S[ST_HAS_LATEST] == 0.0:
        return 0.0, 0.0, P[DOWNLINK_S]
    if use_measured:
        age = max(now - S[ST_LT_MEAS], 0.0)
    else:
        age = P[DOWNLINK_S] + (now - S[ST_LT_ARR])
    return S[ST_LTHETA], S[ST_LNY] - 1.0, age if math.isfinite(age) else P[DOWNLINK_S]


@njit(cache=True, inline="always")
def predict(P, S, win, mem, tabs, theta, n_y, age, now, up):
    """Predictor.predict: (theta, n_y, horizon); the history form through the kept run sum
    (history.propagate_window) when the window allows, else segment by segment."""
    kind = P[PRED_KIND]
    if kind == PRED_NONE:
        return theta, n_y, 0.0
    if kind == PRED_SMITH:
        return smith_predict(P, S, win, mem, tabs, theta, n_y, age, now, up)
    rt, ru, seg_d, seg_u = mem[0], mem[1], mem[2], mem[3]
    run_pow, run_w, step_tab = tabs
    base, n = int(S[ST_HBASE]), int(S[ST_HN])
    if kind == PRED_IMPLICIT:  # ImplicitPredictor.predict: at the last command sent (the solve's start)
        x0, x1 = laws.linear_step(laws.load_paper(P), theta, n_y, value_at(rt, ru, base, n, now, 0.0))
        return x0, x1, P[PRED_HORIZON]
    t_meas = now - age
    if kind != PRED_HISTORY:  # paper: eq. (12) with the command acting at the measurement
        u = value_at(rt, ru, base, n, t_meas - up, 0.0)
        x0, x1 = laws.linear_step(laws.load_paper(P), theta, n_y, u)
        return x0, x1, P[PRED_HORIZON]
    done, x0, x1 = propagate_window(P, win, run_pow, run_w, step_tab, rt, ru, base, n, t_meas - up, now, theta, n_y)
    if not done:
        m = segments(rt, ru, base, n, t_meas - up, now, 0.0, seg_d, seg_u)
        x0, x1 = propagate(P, win, run_pow, run_w, step_tab, seg_d, seg_u, m, theta, n_y)
    return x0, x1, age + up


@njit(cache=True, inline="always")
def record_aim(P, S, aim_t, aim_v, acts_at, theta_c):
    """Aims.record, its extent in S."""
    S[ST_AIM_HEAD], S[ST_AIM_N] = laws.aims_record(aim_t, aim_v, int(S[ST_AIM_HEAD]), int(S[ST_AIM_N]), acts_at,
                                                   theta_c, P[AIMS_KEEP])


@njit(cache=True, inline="always")
def aim_at(S, aim_t, aim_v, t):
    """Aims.at(t): (found, the aim in force at t), its extent in S."""
    head, found, aim = laws.aims_at(aim_t, aim_v, int(S[ST_AIM_HEAD]), int(S[ST_AIM_N]), t)
    S[ST_AIM_HEAD] = head
    return found, aim


@njit(cache=True, inline="always")
def measured_error(S, aim_t, aim_v):
    """Station._measured_error: (found, the newest sample's angle error against its instant's aim)."""
    if S[ST_HAS_LATEST] == 0.0:
        return False, 0.0
    found, aim = aim_at(S, aim_t, aim_v, S[ST_LT_MEAS])
    return found, S[ST_LTHETA] - aim


@njit(cache=True, inline="always")
def pilot(P, S, line, raw, out, r):
    """lockstep.station_step's pilot model at the tick of row r, its task the profile's ``raw``:
    (the station's raw command, the pilot's own n_yc - 1 (NaN unless it flies n_yc: PILOT_NYC), the
    pilot's target before it steps). Without a pilot model: (raw, NaN, NaN)."""
    kind = P[PILOT_KIND]
    if kind == PILOT_NONE:
        return raw, math.nan, math.nan
    target = S[ST_PT0]
    shown_d = out[r - 1, T_THETA_DELAYED_RAD] if r > 0 else 0.0  # as the last tick displayed it
    shown_q = out[r - 1, T_THETA_PRED_RAD] if r > 0 else 0.0
    S[ST_PT0], S[ST_PT1] = laws.linear_step(laws.load_pilot_target(P), S[ST_PT0], S[ST_PT1], raw)
    g = laws.load_pilot(P)
    stick, st = laws.crossover_step(g, laws.load_pilot_state(S), line, laws.pilot_error(g, target, shown_d, shown_q))
    laws.store_pilot_state(S, st)
    if kind == PILOT_NYC:
        return raw, stick, target
    return stick, math.nan, target


@njit(cache=True, inline="always")
def command(P, S, mem, th, ny, tc, tcd, tcdd, u_pilot, keep):
    """Station.command: (u unlimited, s, lambda_hat), the configured law's new state stored in S when
    ``keep`` (a trial of the implicit solve calls the step and drops it). ``u_pilot``: with
    controller direct flown by a pilot model, the pilot's n_yc - 1 (NaN: none, Station's None)."""
    kind, h = P[CTRL_KIND], P[CTRL_DT]
    if kind == CTRL_SPASM:
        g = laws.load_spasm(P)
        use, e_measured = measured_error(S, mem[4], mem[5]) if g.k_i > 0 else (False, 0.0)
        u, s, lam, _xi, st = laws.spasm_step(g, laws.load_spasm_state(S), th, ny, tc, tcd, tcdd, h, e_measured, use)
        if keep:
            laws.store_spasm_state(S, st)
        return u, s, lam
    if kind == CTRL_LQR:
        u, st_lqr = laws.lqr_step(laws.load_lqr(P), laws.load_lqr_state(S), th, ny, tc, tcd, h)
        if keep:
            laws.store_lqr_state(S, st_lqr)
        return u, math.nan, math.nan
    if kind == CTRL_DSMC:
        u, s, st_dsmc = laws.dsmc_step(laws.load_dsmc(P), laws.load_dsmc_state(S), th, ny, tc, tcd, tcdd, h)
        if keep:
            laws.store_dsmc_state(S, st_dsmc)
        return u, s, math.nan
    if not math.isnan(u_pilot):
        return u_pilot, math.nan, math.nan
    return laws.direct_step(laws.load_direct(P), th, tc, tcd), math.nan, math.nan


@njit(cache=True, inline="always")
def implicit(P, S, mem, theta_m, ny_m, tc, tcd, tcdd):
    """Station._implicit: (theta, n_y) predicted over the horizon at the limited command the
    controller computes from that very prediction, solved by rps_gcs's own fixed_point_next
    (each trial the law's step on the state in S, the new state dropped)."""
    g = laws.load_paper(P)  # ImplicitPredictor.step
    sol = laws.fixed_point_start(P[U_LO], P[U_HI], IMPLICIT_TOL)
    while sol.phase != SOLVED:
        x0, x1 = laws.linear_step(g, theta_m, ny_m, sol.u)
        sol = laws.fixed_point_next(sol, command(P, S, mem, x0, x1, tc, tcd, tcdd, math.nan, False)[0])
    return laws.linear_step(g, theta_m, ny_m, sol.u)


@njit(cache=True, inline="always")
def reference(P, S, raw, lrow):
    """(theta_ref, theta_ref_dot, theta_c, theta_c_dot, theta_c_ddot) before the prefilter steps; the
    preview's step from the tick's link row with the measured horizon, else the known one's."""
    x0, x1 = S[ST_PF0], S[ST_PF1]
    if P[PREVIEW] == 0.0:
        g = laws.load_link_preview(lrow) if P[MEASURED] != 0.0 else laws.load_preview(P)
        tc, tcd = laws.linear_step(g, x0, x1, raw)
    else:
        tc, tcd = x0, x1
    return x0, x1, tc, tcd, laws.prefilter_accel(laws.load_prefilter(P), raw, tc, tcd)


@njit(cache=True, forceinline=True, fastmath={"contract"}, error_model="numpy")
def tick(P, S, win, mem, tabs, lrow, now, out, r):
    """Station.tick(now) (no hold; the pilot model's, as lockstep.station_step flies it) into row ``r``
    of ``out`` (layout.ROW_FIELDS: StationTick's order, then the pilot's target; rows
    by index, not as views: a view per tick costs reference counting). ``win``: the history
    predictor's kept run sum (history.window_init); ``mem``: the arrays above; ``tabs``: the history
    predictor's (run_pow, run_w, step_tab); ``lrow``: with the measured horizon, this tick's link row
    (layout.LINK_*, fast.measured), else unread."""
    raw, u_pilot, target = pilot(P, S, mem[9], laws.profile_command(laws.load_profile(P), now), out, r)
    out[r, T_PILOT_TARGET_RAD] = target
    bad = not math.isfinite(raw)
    raw = S[ST_LAST_RAW] if bad else raw
    S[ST_LAST_RAW] = raw
    theta_ref, theta_ref_dot, tc, tcd, tcdd = reference(P, S, raw, lrow)
    use_measured = P[MEASURED] != 0.0 and lrow[LINK_USE] != 0.0
    up = lrow[LINK_UP] if P[MEASURED] != 0.0 else P[UPLINK_S] + P[VEH_DELAY]
    theta_m, ny_m, age = telemetry(P, S, now, use_measured)
    sample_age = now - S[ST_LT_MEAS] if S[ST_HAS_LATEST] != 0.0 else math.inf
    stale = use_measured and not age + up <= P[MAX_HORIZON]  # no age bound in simulation
    th, ny, horizon = predict(P, S, win, mem, tabs, theta_m, ny_m, age, now, up)
    s, lam = math.nan, math.nan
    pred_ok = math.isfinite(th) and math.isfinite(ny)
    bad = bad or not pred_ok
    if stale or not pred_ok:
        u = 0.0
        lam = S[ST_SPASM] if P[CTRL_KIND] == CTRL_SPASM else lam  # SpasmState.lambda_hat
    else:
        if P[PRED_KIND] == PRED_IMPLICIT:
            th, ny = implicit(P, S, mem, theta_m, ny_m, tc, tcd, tcdd)
        u, s, lam = command(P, S, mem, th, ny, tc, tcd, tcdd, u_pilot, True)
    if P[CTRL_KIND] == CTRL_SPASM and laws.load_spasm(P).k_i > 0:  # only the integral reads the aims
        record_aim(P, S, mem[4], mem[5], now + up, tc)
    if not math.isfinite(u):
        bad, u = True, 0.0
    u_lim = min(max(u, P[U_LO]), P[U_HI])
    rt, ru = mem[0], mem[1]
    base, n = record(rt, ru, int(S[ST_HBASE]), int(S[ST_HN]), now, u_lim, P[HIST_KEEP])
    S[ST_HBASE], S[ST_HN] = base, n
    if P[PRED_KIND] == PRED_HISTORY:
        window_append(P, win, tabs[0], tabs[1], rt, ru, n)
    S[ST_PF0], S[ST_PF1] = laws.linear_step(laws.load_prefilter(P).step, S[ST_PF0], S[ST_PF1], raw)
    if not pred_ok:
        th, ny = theta_m, ny_m
    out[r, 0], out[r, 1], out[r, 2], out[r, 3], out[r, 4], out[r, 5] = now, theta_ref, tc, tcd, raw, theta_m
    out[r, 6], out[r, 7], out[r, 8], out[r, 9], out[r, 10], out[r, 11] = ny_m, age, th, ny, horizon, s
    out[r, 12], out[r, 13], out[r, 14], out[r, 15] = lam, u, u_lim, 1.0 if bad else 0.0
    out[r, 16], out[r, 17] = sample_age, 1.0 if stale else 0.0
