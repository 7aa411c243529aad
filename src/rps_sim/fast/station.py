"""Station.tick as numba kernels: profile, prefilter and its preview, the latest telemetry, the
predictor (paper, history, none) and the controllers (spasm, lqr, dsmc, direct), each the
arithmetic of its rps_gcs module in the same order, on numbers pack.py reads from a Station.

The station's mutable state is the float64 vector ``S`` (indices below) plus the command
history arrays (history.py).
"""

from __future__ import annotations

import math

from numba import njit

from rps_sim.fast.history import propagate, propagate_window, record, segments, value_at, window_append
from rps_sim.fast.layout import (CTRL_DSMC, CTRL_KIND, CTRL_LQR, CTRL_SPASM, DIRECT_GAIN, DOWNLINK_S,
                                             DS_C, DS_ETA, DS_KAPPA, DS_KI, DS_T, DS_VG, HIST_KEEP, LQR_K1, LQR_K2,
                                             LQR_K3, LQR_VG, MODEL_V, PF_A10, PF_A11, PF_B1, PF_GAM0, PF_GAM1,
                                             PF_PHI00, PF_PHI01, PF_PHI10, PF_PHI11, PGAM0, PGAM1, PHI00, PHI01,
                                             PHI10, PHI11, PRED_HISTORY, PRED_HORIZON, PRED_KIND, PRED_NONE,
                                             PREVIEW, PROF_AMP, PROF_DUR, PROF_F0, PROF_F1, PROF_KIND, PROF_START,
                                             PROF_WIDTH, PV_GAM0, PV_GAM1, PV_PHI00, PV_PHI01, PV_PHI10, PV_PHI11,
                                             SP_A11, SP_A12, SP_C, SP_EPS, SP_ETA, SP_GAMMA, SP_KS, SP_LMAX, SP_LMIN,
                                             SP_SURFACE, SP_VG, U_HI, U_LO, UPLINK_S, VEH_DELAY, CTRL_DT)

# the station state vector S
ST_PF0, ST_PF1, ST_LAM, ST_INSIDE, ST_LQR_INT, ST_DSMC_INT, ST_LAST_RAW = range(7)
ST_HAS_LATEST, ST_LT_MEAS, ST_LT_ARR, ST_LTHETA, ST_LNY, ST_HBASE, ST_HN = range(7, 14)
N_STATE = 14


@njit(cache=True, inline="always")
def raw_command(P, t):
    """rps_gcs.pilot.reference.raw_command."""
    kind = P[PROF_KIND]
    if kind == 0 or t < P[PROF_START]:
        return 0.0
    tau = t - P[PROF_START]
    amp = P[PROF_AMP]
    if kind == 1:
        return amp
    if kind == 2:
        return amp if tau < P[PROF_WIDTH] else -amp if tau < 2 * P[PROF_WIDTH] else 0.0
    if tau > P[PROF_DUR]:
        return 0.0
    k = (P[PROF_F1] - P[PROF_F0]) / P[PROF_DUR]
    return amp * math.sin(2 * math.pi * (P[PROF_F0] * tau + 0.5 * k * tau * tau))


@njit(cache=True, inline="always")
def ingest(S, t_meas, t_arr, theta, n_y):
    """Station.ingest: keep the newest finite sample by vehicle timestamp."""
    if not (math.isfinite(t_meas) and math.isfinite(t_arr) and math.isfinite(theta) and math.isfinite(n_y)):
        return
    if S[ST_HAS_LATEST] != 0.0 and t_meas <= S[ST_LT_MEAS]:
        return
    S[ST_HAS_LATEST], S[ST_LT_MEAS], S[ST_LT_ARR], S[ST_LTHETA], S[ST_LNY] = 1.0, t_meas, t_arr, theta, n_y


@njit(cache=True, inline="always")
def telemetry(P, S, now):
    """Station._telemetry in known-delay mode: (theta, incremental n_y, age)."""
    if S[ST_HAS_LATEST] == 0.0:
        return 0.0, 0.0, P[DOWNLINK_S]
    age = P[DOWNLINK_S] + (now - S[ST_LT_ARR])
    return S[ST_LTHETA], S[ST_LNY] - 1.0, age if math.isfinite(age) else P[DOWNLINK_S]


@njit(cache=True, inline="always")
def predict(P, S, win, rt, ru, run_pow, run_w, step_tab, seg_d, seg_u, theta, n_y, age, now, up):
    """Predictor.predict: (theta, n_y, horizon); the history form through the kept run sum
    (history.propagate_window) when the window allows, else segment by segment."""
    kind = P[PRED_KIND]
    if kind == PRED_NONE:
        return theta, n_y, 0.0
    base, n = int(S[ST_HBASE]), int(S[ST_HN])
    t_meas = now - age
    if kind != PRED_HISTORY:  # paper: eq. (12) with the command acting at the measurement
        u = value_at(rt, ru, base, n, t_meas - up)
        return (P[PHI00] * theta + P[PHI01] * n_y + P[PGAM0] * u,
                P[PHI10] * theta + P[PHI11] * n_y + P[PGAM1] * u, P[PRED_HORIZON])
    done, x0, x1 = propagate_window(P, win, run_pow, run_w, step_tab, rt, ru, base, n, t_meas - up, now, theta, n_y)
    if not done:
        m = segments(rt, ru, base, n, t_meas - up, now, seg_d, seg_u)
        x0, x1 = propagate(P, win, run_pow, run_w, step_tab, seg_d, seg_u, m, theta, n_y)
    return x0, x1, age + up


@njit(cache=True, inline="always")
def tanh(x):
    """math.tanh within ~2e-16 absolute, off one exp: (e^2x - 1) / (e^2x + 1) (exactly +-1 beyond
    |x| = 20, as tanh rounds; NaN stays NaN). glibc's tanh goes through expm1, twice exp's time: it
    was ~5 % of a batch's CPU, one call a tick."""
    if x > 20.0:
        return 1.0
    if x < -20.0:
        return -1.0
    e = math.exp(2.0 * x)
    return (e - 1.0) / (e + 1.0)


@njit(cache=True, inline="always")
def spasm(P, S, th, ny, tc, tcd, tcdd):
    """Spasm.update: (u, s, lambda_hat used); moves lambda_hat."""
    c = P[SP_C]
    s = c * (th - tc) + ny
    xi = -P[SP_A11] * th - P[SP_A12] * ny + tcd
    regressor = c * xi
    if P[SP_SURFACE] != 0.0:
        n_c = P[SP_VG] * tcd + math.cos(tc) - 1.0
        s -= n_c
        regressor += P[SP_VG] * tcdd - math.sin(tc) * tcd
    lam = S[ST_LAM]
    u = lam * regressor + ny - P[SP_ETA] * tanh(s / P[SP_EPS]) - P[SP_KS] * s
    rate = -P[SP_GAMMA] * s * regressor
    lo, hi = P[SP_LMIN], P[SP_LMAX]
    if (lam >= hi and rate > 0) or (lam <= lo and rate < 0):
        rate = 0.0
    lam_next = lam + rate * P[CTRL_DT]
    if not math.isfinite(lam_next):
        lam_next = lam
    if S[ST_INSIDE] != 0.0:
        lam_next = min(max(lam_next, lo), hi)
    elif lo <= lam_next <= hi:
        S[ST_INSIDE] = 1.0
    elif lam_next > hi:
        lam_next, S[ST_INSIDE] = hi, 1.0
    S[ST_LAM] = lam_next
    return u, s, lam


@njit(cache=True, inline="always")
def lqr(P, S, th, ny, tc, tcd):
    n_ff = P[LQR_VG] * tcd
    e = th - tc
    u = n_ff - P[LQR_K1] * e - P[LQR_K2] * (ny - n_ff) - P[LQR_K3] * S[ST_LQR_INT]
    S[ST_LQR_INT] += e * P[CTRL_DT]
    return u


@njit(cache=True, inline="always")
def dsmc(P, S, th, ny, tc, tcd, tcdd):
    """Dsmc.update: (u, s)."""
    h, vg, c, k_i, eta = P[CTRL_DT], P[DS_VG], P[DS_C], P[DS_KI], P[DS_ETA]
    e = th - tc
    n_c = vg * tcd + math.cos(tc) - 1.0
    n_c_dot = vg * tcdd - math.sin(tc) * tcd
    e_dot = (ny + 1.0 - math.cos(th)) / vg - tcd
    s = c * e + (ny - n_c) + k_i * S[ST_DSMC_INT]
    q = 1.0 - math.exp(-P[DS_KAPPA] * h)
    phi = max(2.0 * eta * h / (1.0 - q), 1e-9)
    beta = 1.0 - math.exp(-h / P[DS_T])
    reach = -q * s - h * eta * max(-1.0, min(1.0, s / phi))
    u = ny + (reach - h * (c * e_dot + k_i * e - n_c_dot)) / beta
    saturated = (u > P[U_HI] and e < 0) or (u < P[U_LO] and e > 0)
    if not saturated and math.isfinite(e):
        S[ST_DSMC_INT] += e * h
    return u, s


@njit(cache=True, inline="always")
def command(P, S, th, ny, tc, tcd, tcdd):
    """Station._command: (u unlimited, s, lambda_hat)."""
    kind = P[CTRL_KIND]
    if kind == CTRL_SPASM:
        return spasm(P, S, th, ny, tc, tcd, tcdd)
    if kind == CTRL_LQR:
        return lqr(P, S, th, ny, tc, tcd), math.nan, math.nan
    if kind == CTRL_DSMC:
        u, s = dsmc(P, S, th, ny, tc, tcd, tcdd)
        return u, s, math.nan
    return P[MODEL_V] / 9.80665 * tcd + P[DIRECT_GAIN] * (tc - th), math.nan, math.nan


@njit(cache=True, inline="always")
def reference(P, S, raw):
    """(theta_ref, theta_ref_dot, theta_c, theta_c_dot, theta_c_ddot) before the prefilter steps."""
    x0, x1 = S[ST_PF0], S[ST_PF1]
    if P[PREVIEW] == 0.0:
        tc = P[PV_PHI00] * x0 + P[PV_PHI01] * x1 + P[PV_GAM0] * raw
        tcd = P[PV_PHI10] * x0 + P[PV_PHI11] * x1 + P[PV_GAM1] * raw
    else:
        tc, tcd = x0, x1
    return x0, x1, tc, tcd, P[PF_A10] * tc + P[PF_A11] * tcd + P[PF_B1] * raw


@njit(cache=True, forceinline=True, fastmath={"contract"}, error_model="numpy")
def tick(P, S, win, rt, ru, run_pow, run_w, step_tab, seg_d, seg_u, now, out, r):
    """Station.tick(now) (profile pilot, known horizon, no hold) into row ``r`` of ``out`` (StationTick's
    order; rows by index, not as views: a view per tick costs reference counting). ``win``: the
    history predictor's kept run sum (history.window_init)."""
    raw = raw_command(P, now)
    bad = not math.isfinite(raw)
    raw = S[ST_LAST_RAW] if bad else raw
    S[ST_LAST_RAW] = raw
    theta_ref, theta_ref_dot, tc, tcd, tcdd = reference(P, S, raw)
    up = P[UPLINK_S] + P[VEH_DELAY]
    theta_m, ny_m, age = telemetry(P, S, now)
    th, ny, horizon = predict(P, S, win, rt, ru, run_pow, run_w, step_tab, seg_d, seg_u, theta_m, ny_m, age, now, up)
    s, lam = math.nan, math.nan
    pred_ok = math.isfinite(th) and math.isfinite(ny)
    bad = bad or not pred_ok
    if not pred_ok:
        u = 0.0
        lam = S[ST_LAM] if P[CTRL_KIND] == CTRL_SPASM else lam
    else:
        u, s, lam = command(P, S, th, ny, tc, tcd, tcdd)
    if not math.isfinite(u):
        bad, u = True, 0.0
    u_lim = min(max(u, P[U_LO]), P[U_HI])
    base, n = record(rt, ru, int(S[ST_HBASE]), int(S[ST_HN]), now, u_lim, P[HIST_KEEP])
    S[ST_HBASE], S[ST_HN] = base, n
    if P[PRED_KIND] == PRED_HISTORY:
        window_append(P, win, run_pow, run_w, rt, ru, n)
    S[ST_PF0], S[ST_PF1] = (P[PF_PHI00] * S[ST_PF0] + P[PF_PHI01] * S[ST_PF1] + P[PF_GAM0] * raw,
                            P[PF_PHI10] * S[ST_PF0] + P[PF_PHI11] * S[ST_PF1] + P[PF_GAM1] * raw)
    if not pred_ok:
        th, ny = theta_m, ny_m
    out[r, 0], out[r, 1], out[r, 2], out[r, 3], out[r, 4], out[r, 5] = now, theta_ref, tc, tcd, raw, theta_m
    out[r, 6], out[r, 7], out[r, 8], out[r, 9], out[r, 10], out[r, 11] = ny_m, age, th, ny, horizon, s
    out[r, 12], out[r, 13], out[r, 14], out[r, 15] = lam, u, u_lim, 1.0 if bad else 0.0
