"""Fit n_y = K/(T s + 1) e^{-d s} u + b to a recorded excitation, pure (numpy/scipy, no I/O).

Inputs are on ONE clock, the station's: commands at the instants they were sent (their own
timestamps), load samples at the instants they were measured (the vehicle's timestamps moved
onto the station clock with the TIMESYNC offset) — never arrival times, so the link's delay is
not mistaken for the vehicle's. The dead time d found is from sending to response: the
uplink plus the vehicle's own delay; the caller subtracts the measured uplink.

d is found by a grid search (the objective is piecewise in d: the command is piecewise
constant), and (T, K, b) by least squares at each d. Confidence: the residual's standard
deviation, R^2, and 1-sigma intervals from the Jacobian (T) and the profile of the residual
over d, both inflated by sqrt(residual correlation length): the residuals of a lag fit are
not white, and treating them as white would claim far too much.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter


@dataclass(frozen=True)
class LoadFit:
    T_s: float
    dead_time_s: float
    gain: float
    bias_g: float
    rms_g: float
    r2: float
    T_std_s: float
    dead_time_std_s: float
    samples: int


def zoh(t_cmd: np.ndarray, u_cmd: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The command held between sends, evaluated at t (0 before the first)."""
    idx = np.searchsorted(t_cmd, t, side="right") - 1
    return np.where(idx >= 0, u_cmd[np.clip(idx, 0, None)], 0.0)


def lag_response(u: np.ndarray, dt_s: float, T_s: float) -> np.ndarray:
    """First-order lag 1/(T s + 1) of a sampled input, y[k] = a y[k-1] + (1 - a)(u[k] + u[k-1])/2,
    a = exp(-dt/T): the input averaged over each step, so a command that changes between two
    grid points is not taken as changing at either (that would bias the dead time by a step)."""
    a = math.exp(-dt_s / T_s)
    return lfilter([0.5 * (1.0 - a), 0.5 * (1.0 - a)], [1.0, -a], u)


def _solve_at(d: float, t: np.ndarray, y: np.ndarray, t_cmd, u_cmd, dt: float, T0: float):
    u = zoh(t_cmd, u_cmd, t - d)

    def resid(p):
        T, K, b = p
        return K * lag_response(u, dt, T) + b - y

    r = least_squares(resid, [T0, 1.0, float(np.median(y))], bounds=([0.02, 0.05, -2.0], [10.0, 10.0, 2.0]))
    return r


def fit_load_response(t_cmd_s, u_cmd_g, t_meas_s, n_y_g, grid_hz: float = 50.0,
                      dead_times_s=np.arange(0.0, 1.5001, 0.01), T0_s: float = 0.5) -> LoadFit:
    """``u_cmd_g``: incremental command (n_yc - 1) at send times; ``n_y_g``: incremental load
    (n_y - 1) at measurement times; all on the station clock, sorted or not."""
    tc, uc = _sorted(t_cmd_s, u_cmd_g)
    tm, ym = _sorted(t_meas_s, n_y_g)
    if tc.size < 10 or tm.size < 50:
        raise ValueError(f"too little data to fit: {tc.size} commands, {tm.size} load samples")
    dt = 1.0 / grid_hz
    t = np.arange(max(tc[0], tm[0]) + float(np.max(dead_times_s)), min(tc[-1], tm[-1]), dt)
    if t.size < 100:
        raise ValueError("the commands and the load samples overlap too little to fit")
    y = np.interp(t, tm, ym)
    if np.ptp(zoh(tc, uc, t)) < 1e-3:
        raise ValueError("the command does not vary: nothing to identify")
    best, profile = None, []
    for d in dead_times_s:
        r = _solve_at(float(d), t, y, tc, uc, dt, T0_s)
        ssr = float(np.sum(r.fun ** 2))
        profile.append(ssr)
        if best is None or ssr < best[1]:
            best = (float(d), ssr, r)
    d, ssr, r = best
    n, p = t.size, 4
    sigma2 = ssr / (n - p)
    corr = _correlation_length(r.fun)
    try:
        cov = np.linalg.inv(r.jac.T @ r.jac) * sigma2 * corr
        T_std = float(math.sqrt(max(cov[0, 0], 0.0)))
    except np.linalg.LinAlgError:
        T_std = float("inf")
    prof = np.asarray(profile)
    inside = np.asarray(dead_times_s)[prof <= ssr + sigma2 * corr]
    d_std = float(0.5 * (inside.max() - inside.min())) if inside.size else float("inf")
    d_std = max(d_std, 0.5 * float(np.min(np.diff(dead_times_s))))  # never below the grid's resolution
    var_y = float(np.var(y))
    return LoadFit(float(r.x[0]), d, float(r.x[1]), float(r.x[2]), math.sqrt(ssr / n),
                   1.0 - ssr / (n * var_y) if var_y > 0 else 0.0, T_std, d_std, int(n))


def _sorted(t, v) -> tuple[np.ndarray, np.ndarray]:
    t, v = np.asarray(t, float), np.asarray(v, float)
    ok = np.isfinite(t) & np.isfinite(v)
    order = np.argsort(t[ok], kind="stable")
    return t[ok][order], v[ok][order]


def _correlation_length(res: np.ndarray) -> float:
    """Samples until the residual's autocorrelation first drops below 1/e (>= 1)."""
    r = res - res.mean()
    if not np.any(r):
        return 1.0
    ac = np.correlate(r, r, mode="full")[r.size - 1:]
    ac = ac / ac[0]
    below = np.nonzero(ac < math.exp(-1.0))[0]
    return float(max(below[0], 1)) if below.size else float(r.size)
