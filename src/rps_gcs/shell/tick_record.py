"""What one control tick shows on the display: the engineering series, after the command is out
(pure: the tick in, the named values out)."""

from __future__ import annotations

from rps_gcs.display.rerun_display import DEG
from rps_gcs.station import LinkEstimate, StationTick


def tick_scalars(tick: StationTick, n_yc: float, est: LinkEstimate, loss: float) -> dict[str, float]:
    """The series of one tick that commanded ``n_yc`` (total g) over the link ``est``."""
    return {
        "fpa/ref": tick.theta_ref_rad * DEG, "fpa/predicted": tick.theta_pred_rad * DEG,
        "ny/predicted": tick.n_y_pred_g, "ctrl/s": tick.s, "ctrl/lambda_hat": tick.lambda_hat,
        "ctrl/n_yc": n_yc, "link/telemetry_age_s": tick.telemetry_age_s,
        # the age of the sample this tick flew, on the vehicle's clock, and whether it held for it
        "link/sample_age_s": tick.sample_age_s, "ctrl/held_stale": float(tick.stale),
        "link/uplink_s": est.uplink_s if est.valid else float("nan"),
        "link/downlink_s": est.downlink_s if est.valid else float("nan"),
        "link/loss": loss,
    }
