"""What one control tick leaves behind: the station's timing, the flight record, the HUD's last
tick and the engineering series on the display (after the command is out)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from rps_gcs.display.rerun_display import DEG
from rps_gcs.station import StationTick

if TYPE_CHECKING:
    from rps_gcs.process import GcsProcess


def record_tick(proc: GcsProcess, t_in: float, now: float, tau: float, tick: StationTick, n_yc: float) -> None:
    """``t_in``: the tick's start on the process clock; ``now``: its station time on the grid."""
    t_out = proc.clock()
    rec = proc.record
    rec.compute_s.append(t_out - t_in)
    latest = proc.station.latest
    if latest is not None and latest.t_arrival_s != proc._used_arrival:  # first use of this sample
        proc._used_arrival = latest.t_arrival_s
        rec.sample_to_command_s.append(t_out - proc.t0 - latest.t_arrival_s)
    rec.tick(tau, now, tick.theta_ref_rad, n_yc, tick.lambda_hat, tick.s)
    proc.hud.tick(tick, n_yc)
    est = proc.link.estimate
    proc.outputs.scalars(now, {
        "fpa/ref": tick.theta_ref_rad * DEG, "fpa/predicted": tick.theta_pred_rad * DEG,
        "ny/predicted": tick.n_y_pred_g, "ctrl/s": tick.s, "ctrl/lambda_hat": tick.lambda_hat,
        "ctrl/n_yc": n_yc, "link/telemetry_age_s": tick.telemetry_age_s,
        # the age of the sample this tick flew, on the vehicle's clock, and whether it held for it
        "link/sample_age_s": tick.sample_age_s, "ctrl/held_stale": float(tick.stale),
        "link/uplink_s": est.uplink_s if est.valid else float("nan"),
        "link/downlink_s": est.downlink_s if est.valid else float("nan"),
        "link/loss": proc.link.loss(now),
    })
