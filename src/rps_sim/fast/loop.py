"""The pieces of lockstep.run's instant that lanes.lanes_kernel calls per scenario: the envelope
check, the samples and the telemetry count.
"""

from __future__ import annotations

import math

from numba import njit

from rps_sim.fast.layout import (DNA, ENV_ALPHA, ENV_GAMMA, ENV_NY, N_STEPS, PLANT_FIRST_ORDER, PLANT_KIND, SPTM,
                                 STOP_ENVELOPE, STOP_NAN, V_MAX, V_MIN)
from rps_sim.fast.plant import sample_first_order, sample_nonlinear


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
def telemetry_sends(P):
    """How many telemetry samples a run of P sends (one every SPTM plant steps, step 0 included)."""
    return int(P[N_STEPS]) // int(P[SPTM]) + 1
