"""Run metrics and the run status. Definitions are repeated in docs/results.md.

Status, in order of precedence:
- ``nan``: a state became non-finite.
- ``diverged``: the vehicle left the envelope (|gamma| > 1.2 rad, |alpha| > 0.6 rad,
  |n_y| > 12 g, V outside 120..400 m/s), or over the last 5 s the angle error never came
  below 0.05 rad (it did not converge to the reference).
- ``limit_cycle``: bounded, but over the last 5 s the command n_yc swings more than 0.5 g
  peak to peak or the angle error more than 0.02 rad peak to peak.
- ``settled``: otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np

LAST_WINDOW_S = 5.0
IAE_WINDOW_S = 20.0
N_YC_P2P_LIMIT_G = 0.5
ERR_P2P_LIMIT_RAD = 0.02
NOT_CONVERGED_RAD = 0.05


def classify(t: np.ndarray, err: np.ndarray, n_yc: np.ndarray, stopped: str | None) -> str:
    if stopped == "nan" or not (np.all(np.isfinite(err)) and np.all(np.isfinite(n_yc))):
        return "nan"
    if stopped is not None:
        return "diverged"
    last = t >= t[-1] - LAST_WINDOW_S
    if np.min(np.abs(err[last])) > NOT_CONVERGED_RAD:
        return "diverged"
    if np.ptp(n_yc[last]) > N_YC_P2P_LIMIT_G or np.ptp(err[last]) > ERR_P2P_LIMIT_RAD:
        return "limit_cycle"
    return "settled"


def compute(result) -> dict[str, Any]:
    """metrics.json for a SimResult (keys listed in docs/results.md)."""
    cfg = result.config
    f = cfg.file
    t = result.array("t_s")
    theta_ref = result.array("theta_ref_rad")
    theta = result.truth_array("gamma_rad")
    n_yc = result.array("u_g") + 1.0
    err = theta_ref - theta
    iae_mask = t <= IAE_WINDOW_S + 1e-9
    last = t >= t[-1] - LAST_WINDOW_S
    after10 = t >= 10.0
    # The same error with the reference shifted by the true uplink delay: what no station can
    # remove (the vehicle cannot answer the pilot sooner than the uplink).
    shifted = np.interp(t - f.link.uplink_delay_s, t, theta_ref, left=0.0)
    status = classify(t, err, n_yc, result.stopped_early)
    lam = result.array("lambda_hat")
    pred = result.predictor
    finite = lambda v: float(v) if np.isfinite(v) else None  # noqa: E731
    return {
        "config": cfg.path,
        "name": f.name,
        "seed": f.sim.seed,
        "controller": f.controller.kind,
        "predictor": f.predictor.kind,
        "uplink_delay_s": f.link.uplink_delay_s,
        "downlink_delay_s": f.link.downlink_delay_s,
        "predictor_uplink_s": cfg.predictor_uplink_s,
        "predictor_downlink_s": cfg.predictor_downlink_s,
        "predictor_horizon_s": pred.horizon_s,
        "control_rate_hz": f.station.control_rate_hz,
        "plant_rate_hz": f.sim.plant_rate_hz,
        "duration_s": float(t[-1]),
        "iae_theta_rad_s": finite(np.trapezoid(np.abs(err[iae_mask]), t[iae_mask])),
        "iae_theta_uplink_shifted_rad_s": finite(np.trapezoid(np.abs((shifted - theta)[iae_mask]), t[iae_mask])),
        "final_abs_error_rad": finite(abs(err[-1])),
        "max_abs_error_after_10s_rad": finite(np.max(np.abs(err[after10]))) if after10.any() else None,
        "n_yc_peak_to_peak_last_5s_g": finite(np.ptp(n_yc[last])),
        "n_yc_max_abs_g": finite(np.max(np.abs(n_yc))),
        "lambda_hat_final": finite(lam[-1]) if f.controller.kind == "spasm" else None,
        "status": status,
        "stopped_early": result.stopped_early,
        "Phi": pred.Phi.tolist(),
        "Theta": pred.Theta.tolist(),
        "uncertainty": {
            "enabled": result.resolved_uncertainty.enabled,
            "delta_drag": result.resolved_uncertainty.delta_drag,
            "delta_lift": result.resolved_uncertainty.delta_lift,
            "delta_moment": result.resolved_uncertainty.delta_moment,
        },
        "sim_wall_s": result.sim_wall_s,
    }
