"""Is a lockstep loop stable? The linearised sampled closed loop (sim.linearise) and, beside it,
the envelope of a long nonlinear run; ``judge(cfg)`` is the pure per-scenario status.

Statuses:
- ``stable`` / ``unstable``: the linear loop's slowest mode decays / grows faster than
  ``SIGMA_MARGINAL_PER_S`` (σ = ln ρ_tick · control rate, in 1/s; ρ_tick the growth per tick);
- ``marginal``: |σ| below it (a mode that takes over 1000 s to double or halve);
- ``limit_cycle``: the linear loop is stable but the long nonlinear run keeps oscillating
  (n_yc swinging more than ``N_YC_P2P_LIMIT_G`` with an envelope that neither grows nor decays):
  SPASM's switching, which the boundary-layer linearisation cannot show.

Both judge level flight about the trim: the linearisation is taken there, and the long run
flies a doublet (``LONG_RUN_SETS``) so that it returns there, instead of the case's step, whose
20° climb would carry the aircraft 10 km up in a 120 s run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rps_gcs.metrics import N_YC_P2P_LIMIT_G
from rps_gcs.station import Station
from rps_sim.config import SimConfig
from rps_sim.linearise import PlantMap, Timing, controller_rows, predictor_rows, timing

SIGMA_MARGINAL_PER_S = 1e-3
LINEAR_PREDICTORS = ("none", "paper", "history")
LONG_RUN_SETS = ["reference.profile.kind=doublet", "reference.profile.amplitude_rad=0.1",
                 "reference.profile.width_s=2.0", "reference.profile.start_s=1.0"]
WINDOW_S = 10.0  # envelope windows of the long run
SIGMA_LONG_PER_S = 0.01  # an envelope changing slower than this over the run: sustained


@dataclass(frozen=True)
class LinearVerdict:
    status: str
    rho_per_tick: float
    sigma_per_s: float  # growth rate of the slowest mode (negative: decays)
    dimension: int


def _blocks(t: Timing, n_x: int, n_hist: int, nz: int) -> tuple[int, int, int, int, int]:
    d_y = max(1, max(t.sample_lag))
    n_u = max(n_hist, t.up_ticks + 2)
    iy, iu = n_x, n_x + 2 * d_y
    iz = iu + n_u
    return d_y, n_u, iy, iu, iz + nz


def tick_matrices(cfg: SimConfig, lambda_hat: float | None = None, gamma_op_rad: float = 0.0) -> list[np.ndarray]:
    """The m tick matrices ξ_{k+1} = M_p ξ_k (p = k mod m), ξ = [x, y_{k-1..}, u_{k-1..}, z]."""
    f, t = cfg.file, timing(cfg)
    if f.predictor.kind not in LINEAR_PREDICTORS:  # smith keeps its own state; the implicit one solves a fixed point
        raise ValueError(f"the linear judge covers predictor.kind {', '.join(LINEAR_PREDICTORS)}, "
                         f"not {f.predictor.kind!r}")
    plant = PlantMap(cfg, gamma_op_rad)
    station = Station(f.controller, f.predictor, f.reference, f.station.control_rate_hz,
                      cfg.predictor_uplink_s, cfg.predictor_downlink_s)
    C = plant.c()
    n_x = len(plant.x0)
    A, B = plant.ab(t.steps_per_tick)
    A1, B1 = plant.ab(t.up_steps) if t.up_steps else (None, None)
    A2, B2 = plant.ab(t.steps_per_tick - t.up_steps) if t.up_steps else (None, None)
    x_op = plant.output(plant.x0) - np.array([0.0, 1.0])
    Kx, Kz, Az, Bz = controller_rows(station, x_op, gamma_op_rad, lambda_hat)
    n_hist = math.ceil((max(t.ages_s) + t.up_assumed_s) / t.h_s) + 2
    d_y, n_u, iy, iu, n = _blocks(t, n_x, n_hist, len(Kz))
    iz = n - len(Kz)
    out = []
    for p in range(t.m):
        P, W = predictor_rows(station, t.ages_s[p], t.up_assumed_s, n_hist, t.h_s)
        lag = t.sample_lag[p]
        y_rows = np.zeros((2, n))
        if lag == 0:
            y_rows[:, :n_x] = C
        else:
            y_rows[:, iy + 2 * (lag - 1): iy + 2 * lag] = np.eye(2)
        xh = P @ y_rows
        xh[:, iu: iu + n_hist] += W
        r_u = Kx @ xh
        r_u[iz:] += Kz
        M = np.zeros((n, n))
        u_of = lambda j: r_u if j == 0 else np.eye(n)[iu + j - 1]  # noqa: E731  row of u_{k-j}
        if t.up_steps:
            M[:n_x, :n_x] = A2 @ A1
            M[:n_x] += np.outer(A2 @ B1, u_of(t.up_ticks + 1)) + np.outer(B2, u_of(t.up_ticks))
        else:
            M[:n_x, :n_x] = A
            M[:n_x] += np.outer(B, u_of(t.up_ticks))
        M[iy: iy + 2, :n_x] = C
        M[iy + 2: iy + 2 * d_y, iy: iy + 2 * (d_y - 1)] = np.eye(2 * (d_y - 1))
        M[iu] = r_u
        M[iu + 1: iu + n_u, iu: iu + n_u - 1] = np.eye(n_u - 1)
        if len(Kz):
            M[iz:, iz:] = Az
            M[iz:] += Bz @ xh
        out.append(M)
    return out


def linear_verdict(cfg: SimConfig, lambda_hat: float | None = None) -> LinearVerdict:
    Ms = tick_matrices(cfg, lambda_hat)
    mono = Ms[0]
    for M in Ms[1:]:
        mono = M @ mono
    rho = float(np.max(np.abs(np.linalg.eigvals(mono)))) ** (1.0 / len(Ms))
    sigma = math.log(rho) * cfg.file.station.control_rate_hz if rho > 0 else -math.inf
    status = "marginal" if abs(sigma) < SIGMA_MARGINAL_PER_S else "stable" if sigma < 0 else "unstable"
    return LinearVerdict(status, rho, sigma, mono.shape[0])


def envelope(result) -> dict:
    """n_yc peak to peak per ``WINDOW_S`` window after the manoeuvre, and the growth rate of
    the envelope (1/s, a least-squares slope of its log over the run's second half)."""
    t = result.array("t_s")
    u = result.array("u_g")
    edges = np.arange(10.0, t[-1] + 1e-9, WINDOW_S)
    p2p = [float(np.ptp(u[(t >= a) & (t < a + WINDOW_S)])) for a in edges[:-1]]
    mids = edges[:-1] + WINDOW_S / 2
    half = len(p2p) // 2
    logs = np.log(np.maximum(np.array(p2p[half:]), 1e-12))
    slope = float(np.polyfit(mids[half:], logs, 1)[0]) if len(logs) >= 2 else float("nan")
    return {"window_s": WINDOW_S, "n_yc_p2p_g": p2p, "growth_per_s": slope}


def long_status(result) -> tuple[str, dict]:
    """``stable`` / ``unstable`` / ``limit_cycle`` of a long nonlinear run from its envelope."""
    if result.stopped_early:
        return "unstable", {"stopped_early": result.stopped_early}
    env = envelope(result)
    g, last = env["growth_per_s"], env["n_yc_p2p_g"][-1] if env["n_yc_p2p_g"] else float("nan")
    if not math.isfinite(g):
        raise ValueError("the long run is too short for its envelope (two windows after 10 s at least)")
    if g > SIGMA_LONG_PER_S:
        return "unstable", env
    if g < -SIGMA_LONG_PER_S or last <= N_YC_P2P_LIMIT_G:
        return "stable", env
    return "limit_cycle", env


def judge(cfg: SimConfig, long_cfg: SimConfig | None = None, lambda_hat: float | None = None) -> tuple[str, dict]:
    """The status of one scenario: the linear loop's, refined by a long nonlinear run of
    ``long_cfg`` when given (a stable linear loop whose run keeps oscillating is a
    ``limit_cycle``; a run that diverges or leaves the envelope is ``unstable``). Pure: no files."""
    lin = linear_verdict(cfg, lambda_hat)
    details = {"linear": lin.__dict__}
    if long_cfg is None:
        return lin.status, details
    from rps_sim.lockstep import run

    st, env = long_status(run(long_cfg))
    details["long"] = {"status": st, **env}
    if lin.status == "stable" and st != "stable":
        return st, details
    return lin.status, details
