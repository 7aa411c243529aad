"""The Smith and filtered Smith predictors' model flown beside the vehicle, as numba kernels
(rps_gcs/prediction/smith.py's SmithPredictor): its stored states (model time tau, x) live in
the arrays ``sm_tau``/``sm_x0``/``sm_x1``, never shifted, the kept part [ST_SM_HEAD, ST_SM_N)
pruned exactly when and where SmithPredictor prunes its lists; the model between them is
propagated through the command history with history.py's segments and propagate, as
SmithPredictor.model_state does with CommandHistory.segments and predictor.propagate. The
prediction itself is smith.smith_step, compiled (laws.py).
"""

from __future__ import annotations

from numba import njit

from rps_gcs.prediction.smith import PRUNE_AFTER
from rps_sim.fast import laws
from rps_sim.fast.history import bisect_right, propagate, segments
from rps_sim.fast.layout import SM_KEEP, ST_HBASE, ST_HN, ST_SM_HEAD, ST_SM_N


@njit(cache=True, inline="always")
def _tau_right(tau, head, n, x):
    """bisect.bisect_right over the kept states' times tau[head:n], as an index into tau (the
    command history's search, whose logical index counts a -inf entry 0)."""
    return head + bisect_right(tau, head, n, x) - 1


@njit(cache=True, inline="always")
def model_at(P, S, win, mem, tabs, t, up):
    """SmithPredictor.model_state(t): the model's (x0, x1) at vehicle time t."""
    rt, ru, seg_d, seg_u, tau, xs0, xs1 = mem[0], mem[1], mem[2], mem[3], mem[6], mem[7], mem[8]
    run_pow, run_w, step_tab = tabs
    base, n = int(S[ST_HBASE]), int(S[ST_HN])
    i = _tau_right(tau, int(S[ST_SM_HEAD]), int(S[ST_SM_N]), t) - 1
    if i >= int(S[ST_SM_HEAD]):
        m = segments(rt, ru, base, n, tau[i] - up, t - up, 0.0, seg_d, seg_u)
        return propagate(P, win, run_pow, run_w, step_tab, seg_d, seg_u, m, xs0[i], xs1[i])
    if n == base or t - up <= rt[base]:  # before the first command kept: at rest
        return 0.0, 0.0
    m = segments(rt, ru, base, n, rt[base], t - up, 0.0, seg_d, seg_u)
    return propagate(P, win, run_pow, run_w, step_tab, seg_d, seg_u, m, 0.0, 0.0)


@njit(cache=True, inline="always")
def advance_to(P, S, win, mem, tabs, t, up):
    """SmithPredictor._advance(t): the model at t, stored when t is the newest time."""
    x0, x1 = model_at(P, S, win, mem, tabs, t, up)
    tau, xs0, xs1 = mem[6], mem[7], mem[8]
    head, n = int(S[ST_SM_HEAD]), int(S[ST_SM_N])
    if n == head or t > tau[n - 1]:
        tau[n], xs0[n], xs1[n] = t, x0, x1
        n += 1
        cut = _tau_right(tau, head, n, t - P[SM_KEEP]) - head
        if cut > PRUNE_AFTER:
            head += cut
        S[ST_SM_HEAD], S[ST_SM_N] = head, n
    return x0, x1


@njit(cache=True, inline="always")
def smith_predict(P, S, win, mem, tabs, theta, n_y, age, now, up):
    """SmithPredictor.predict: (theta, n_y, horizon), the predictor's state moved in S."""
    t0, t1 = advance_to(P, S, win, mem, tabs, now + up, up)
    m0, m1 = model_at(P, S, win, mem, tabs, now - age, up)
    h = age + up
    x0, x1, st = laws.smith_step(laws.load_smith(P), laws.load_smith_state(S), t0, t1, m0, m1, theta, n_y, now, h)
    laws.store_smith_state(S, st)
    return x0, x1, h
