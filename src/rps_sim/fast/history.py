"""The station's command history and the history predictor's propagation as numba kernels.

The history is rps_gcs/prediction/history.py's own functions compiled (the arrays ``rt``/``ru``
never shifted, ``base`` where the kept part starts; the station's u0 is 0.0), so ``value_at``
and ``segments`` give CommandHistory's answers, stale queries included.

``propagate`` is prediction/predictor.py's: runs of >= 4 equal durations (keyed to 1 µs) take
RunCache's Phi^n and weights (``run_pow``/``run_w``, read from the station's own RunCache);
single steps take StepCache's (Phi, Theta B) for the keys in ``step_tab`` (rows: key, values;
read from the station's StepCache for one control period) and the closed form below for others
(it agrees with the Van Loan exponential to ~1e-16).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rps_gcs.prediction import history as H
from rps_sim.fast.laws import compile_calls_to
from rps_sim.fast.layout import A00, A01, A11, B0, B1, RUN_KEY, STEP_QUANTUM


# the history itself: rps_gcs's functions, compiled (kept_value_at and kept_record call the
# search: numba compiles those calls as the function's own body)
compile_calls_to(H.kept_bisect_right)
bisect_right = njit(inline="always")(H.kept_bisect_right)
value_at = njit(inline="always")(H.kept_value_at)
record = njit(inline="always")(H.kept_record)
segments = njit(inline="always")(H.kept_segments)


@njit(cache=True, inline="always")
def transition(P, tau):
    """(Phi00, Phi01, Phi10, Phi11, gam0, gam1) of the station's upper-triangular model over tau:
    Phi = e^{A tau}, gam = (integral_0^tau e^{A s} ds) B, in closed form (a != d)."""
    a, b, d = P[A00], P[A01], P[A11]
    ea, ed = math.exp(a * tau), math.exp(d * tau)
    ia = tau if a == 0.0 else math.expm1(a * tau) / a
    i_d = tau if d == 0.0 else math.expm1(d * tau) / d
    phi01 = b * ea * math.expm1((d - a) * tau) / (d - a)
    th01 = b * (i_d - ia) / (d - a)
    return ea, phi01, 0.0, ed, ia * P[B0] + th01 * P[B1], i_d * P[B1]


@njit(cache=True, inline="always")
def step_entry(P, step_tab, win, dt):
    """StepCache.get(dt): the table's entry, else the closed form, remembered in ``win``'s last
    MEMO_N keys (the partial first segment of a prediction repeats its duration from tick to tick:
    the closed form's five exponentials would be most of a tick; the remembered values are its
    own, the same bits)."""
    key = np.rint(dt / P[STEP_QUANTUM])  # rint: round() without its slow path (both half-even)
    for r in range(step_tab.shape[0]):
        if step_tab[r, 0] == key:
            return (step_tab[r, 1], step_tab[r, 2], step_tab[r, 3], step_tab[r, 4], step_tab[r, 5],
                    step_tab[r, 6])
    for slot in range(MEMO_N):
        m = W_MEMO + MEMO_ROW * slot
        if win[m] == key:
            return win[m + 1], win[m + 2], win[m + 3], win[m + 4], win[m + 5], win[m + 6]
    v = transition(P, key * P[STEP_QUANTUM])
    slot = int(win[W_MEMO_NEXT])
    m = W_MEMO + MEMO_ROW * slot
    win[m] = key
    for i in range(6):
        win[m + 1 + i] = v[i]
    win[W_MEMO_NEXT] = (slot + 1) % MEMO_N
    return v


@njit(cache=True, inline="always")
def run_sum(run_w, u, start, m):
    """W^T u over the m commands u[start:start + m] with RunCache's weights (oldest first)."""
    w0, w1 = 0.0, 0.0
    for j in range(m):
        uj = u[start + j]
        w0 += run_w[m - 1 - j, 0] * uj
        w1 += run_w[m - 1 - j, 1] * uj
    return w0, w1


@njit(cache=True, inline="always")
def run_of(P, run_pow, run_w, seg_d, seg_u, i, n_run, x0, x1):
    """x after n_run equal steps: RunCache's Phi^n x + W^T u (its own matrices when the key is the
    control period's, else the same products built from the closed form)."""
    key = np.rint(seg_d[i] * 1e6)
    if key == P[RUN_KEY] and n_run < run_pow.shape[0]:
        w0, w1 = run_sum(run_w, seg_u, i, n_run)
        return (run_pow[n_run, 0, 0] * x0 + run_pow[n_run, 0, 1] * x1 + w0,
                run_pow[n_run, 1, 0] * x0 + run_pow[n_run, 1, 1] * x1 + w1)
    p00, p01, p10, p11, g0, g1 = transition(P, key * 1e-6)
    q00, q01, q10, q11 = 1.0, 0.0, 0.0, 1.0  # Phi^k, k = n-1-j as j runs down
    w0, w1 = 0.0, 0.0
    for j in range(n_run - 1, -1, -1):
        u = seg_u[i + j]
        w0 += (q00 * g0 + q01 * g1) * u
        w1 += (q10 * g0 + q11 * g1) * u
        q00, q01, q10, q11 = (p00 * q00 + p01 * q10, p00 * q01 + p01 * q11,
                              p10 * q00 + p11 * q10, p10 * q01 + p11 * q11)
    return q00 * x0 + q01 * x1 + w0, q10 * x0 + q11 * x1 + w1


@njit(cache=True, inline="always")
def propagate(P, win, run_pow, run_w, step_tab, seg_d, seg_u, m, x0, x1):
    """predictor.propagate over the m segments (``win``: step_entry's memory)."""
    i = 0
    while i < m:
        key = np.rint(seg_d[i] * 1e6)
        j = i + 1
        while j < m and np.rint(seg_d[j] * 1e6) == key:
            j += 1
        if j - i >= 4:
            x0, x1 = run_of(P, run_pow, run_w, seg_d, seg_u, i, j - i, x0, x1)
        else:
            for k in range(i, j):
                p11, p12, p21, p22, g1, g2 = step_entry(P, step_tab, win, seg_d[k])
                u = seg_u[k]
                x0, x1 = p11 * x0 + p12 * x1 + g1 * u, p21 * x0 + p22 * x1 + g2 * u
        i = j
    return x0, x1


def empty_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tables for a predictor that never propagates (paper, none)."""
    return np.zeros((1, 2, 2)), np.zeros((1, 2)), np.zeros((0, 7))


# The run sum kept from tick to tick. ``propagate``'s run path adds W^T u over the run's commands,
# O(run length) a tick, while the run of one tick is the last one's with a command appended at the
# end and a few dropped at the start. ``win`` (float64[WIN_SIZE]) keeps that sum over physical
# records [a, n): win = (a, sum0, sum1, appends since the last exact sum, the last record whose
# full segment's key is not the control period's, the record found at the last query's start),
# sum = sum_{r=a}^{n-1} run_w[n-1-r] ru[r], the weights Phi^k Gamma by age k. An append is
# sum <- Phi sum + Gamma u (the weights age by one); moving ``a`` adds or subtracts one record's
# term. Every RESYNC appends (and whenever the window would outgrow the tables) the sum is formed
# again in the reference's order (run_sum), so the round-off of the recursion (Phi's eigenvalues
# are 1 and exp(-dt/T): it adds, it does not grow) stays bounded.
W_A, W_S0, W_S1, W_COUNT, W_LASTBAD, W_HINT = range(6)
# then step_entry's memory: the next slot to fill, MEMO_N slots of (key, its six values)
W_MEMO_NEXT, W_MEMO, MEMO_ROW, MEMO_N = 6, 7, 7, 4
WIN_SIZE = W_MEMO + MEMO_ROW * MEMO_N
RESYNC = 256


@njit(cache=True, inline="always")
def window_init(win):
    win[W_A], win[W_S0], win[W_S1], win[W_COUNT], win[W_LASTBAD], win[W_HINT] = 0.0, 0.0, 0.0, 0.0, -1.0, 0.0
    win[W_MEMO_NEXT] = 0.0
    for slot in range(MEMO_N):
        win[W_MEMO + MEMO_ROW * slot] = -1.0  # no key: keys are durations in quanta, >= 0


@njit(cache=True, inline="always")
def window_append(P, win, run_pow, run_w, rt, ru, n):
    """After ``record`` appended record n - 1: age the sum and append its command."""
    r = n - 1
    if r >= 1 and np.rint((rt[r] - rt[r - 1]) * 1e6) != P[RUN_KEY]:
        win[W_LASTBAD] = r - 1
    a = int(win[W_A])
    if n - a >= run_w.shape[0]:  # too long for the tables: start again, empty
        win[W_A], win[W_S0], win[W_S1], win[W_COUNT] = n, 0.0, 0.0, 0.0
        return
    win[W_COUNT] += 1.0
    if win[W_COUNT] >= RESYNC:
        win[W_S0], win[W_S1] = run_sum(run_w, ru, a, n - a)
        win[W_COUNT] = 0.0
        return
    s0, s1, u = win[W_S0], win[W_S1], ru[r]
    win[W_S0] = run_pow[1, 0, 0] * s0 + run_pow[1, 0, 1] * s1 + run_w[0, 0] * u
    win[W_S1] = run_pow[1, 1, 0] * s0 + run_pow[1, 1, 1] * s1 + run_w[0, 1] * u


@njit(cache=True, inline="always")
def _window_move(win, run_w, ru, n, a_to):
    a = int(win[W_A])
    s0, s1 = win[W_S0], win[W_S1]
    if abs(a - a_to) > n - a_to:  # cheaper to form it anew
        s0, s1 = run_sum(run_w, ru, a_to, n - a_to)
        win[W_COUNT] = 0.0
    else:
        while a > a_to:
            a -= 1
            s0 += run_w[n - 1 - a, 0] * ru[a]
            s1 += run_w[n - 1 - a, 1] * ru[a]
        while a < a_to:
            s0 -= run_w[n - 1 - a, 0] * ru[a]
            s1 -= run_w[n - 1 - a, 1] * ru[a]
            a += 1
    win[W_A], win[W_S0], win[W_S1] = a_to, s0, s1


@njit(cache=True, inline="always")
def propagate_window(P, win, run_pow, run_w, step_tab, rt, ru, base, n, t0, t1, x0, x1):
    """propagate(segments(t0, t1)) when those segments are one partial segment, then full control
    periods up to t1 (the station's steady state): the run's W^T u from ``win``. Returns
    (done, x0, x1); done is False when the segments are anything else (then nothing is moved)."""
    if t1 <= t0 or n - base < 2 or t0 < rt[base]:
        return False, x0, x1
    # the record holding at t0 (bisect_right's answer, found from the last query's: a step or two)
    p = min(max(int(win[W_HINT]), base), n - 1)
    while p > base and rt[p] > t0:
        p -= 1
    while p + 1 < n and rt[p + 1] <= t0:
        p += 1
    win[W_HINT] = p
    if p + 1 > n - 1:
        return False, x0, x1
    key = P[RUN_KEY]
    if win[W_LASTBAD] >= p + 1 or np.rint((t1 - rt[n - 1]) * 1e6) != key:
        return False, x0, x1
    first = rt[p + 1] - t0
    joins = np.rint(first * 1e6) == key
    a_to = p if joins else p + 1
    m = n - a_to
    if m < 4 or m >= run_pow.shape[0] or m > run_w.shape[0]:
        return False, x0, x1
    if not joins:  # a group of one: StepCache's entry
        p11, p12, p21, p22, g1, g2 = step_entry(P, step_tab, win, first)
        u = ru[p]
        x0, x1 = p11 * x0 + p12 * x1 + g1 * u, p21 * x0 + p22 * x1 + g2 * u
    _window_move(win, run_w, ru, n, a_to)
    return (True, run_pow[m, 0, 0] * x0 + run_pow[m, 0, 1] * x1 + win[W_S0],
            run_pow[m, 1, 0] * x0 + run_pow[m, 1, 1] * x1 + win[W_S1])
