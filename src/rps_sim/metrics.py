"""metrics.json of a lockstep run. The status definitions live in rps_gcs.metrics (the ground
station computes the same keys for summary.json) and are repeated in docs/results.md."""

from __future__ import annotations

from typing import Any

import numpy as np

from rps_gcs.metrics import IAE_WINDOW_S, tracking_metrics


def compute(result) -> dict[str, Any]:
    """metrics.json for a SimResult (keys listed in docs/results.md)."""
    cfg = result.config
    f = cfg.file
    t = result.array("t_s")
    theta_ref = result.array("theta_ref_rad")
    theta = result.truth_array("gamma_rad")
    n_yc = result.array("u_g") + 1.0
    tm = tracking_metrics(t, theta_ref, theta, n_yc, result.stopped_early)
    # The same error with the reference shifted by the true uplink delay: what no station can
    # remove (the vehicle cannot answer the pilot sooner than the uplink).
    shifted = np.interp(t - f.link.uplink_delay_s, t, theta_ref, left=0.0)
    iae_mask = t <= IAE_WINDOW_S + 1e-9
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
        "iae_theta_rad_s": tm["iae_theta_rad_s"],
        "iae_theta_uplink_shifted_rad_s": finite(np.trapezoid(np.abs((shifted - theta)[iae_mask]), t[iae_mask])),
        "final_abs_error_rad": tm["final_abs_error_rad"],
        "max_abs_error_after_10s_rad": tm["max_abs_error_after_10s_rad"],
        "n_yc_peak_to_peak_last_5s_g": tm["n_yc_peak_to_peak_last_5s_g"],
        "n_yc_max_abs_g": tm["n_yc_max_abs_g"],
        "lambda_hat_final": finite(lam[-1]) if f.controller.kind == "spasm" else None,
        "status": tm["status"],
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
        "link": link_metrics(result, finite),
    }


def link_metrics(result, finite) -> dict[str, Any]:
    """The links' counters per direction (TIMESYNC packets included; ``lost`` counts corrupted
    frames, which the receiver's CRC drops) and, with the measured horizon, the station's final
    measured uplink / downlink / RTT."""
    f = result.config.file
    out: dict[str, Any] = {"uplink_netem": f.link.uplink_netem, "downlink_netem": f.link.downlink_netem,
                           **result.link_counters}
    m = result.measured_link
    if m is not None:
        out["measured"] = {"valid": m.valid, "uplink_s": finite(m.uplink_s), "downlink_s": finite(m.downlink_s),
                           "rtt_s": finite(m.rtt_s)}
    return out
