"""Write a SimResult as a Rerun recording through the station's display module."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rps_gcs.display.rerun_display import DEG, Display


def write_rrd(r, path: Path) -> None:
    t = r.array("t_s")
    up = r.config.file.link.uplink_delay_s
    down = r.config.file.link.downlink_delay_s
    with Display(path, application_id="rps-sim", recording_id=f"sim-{r.config.file.name}") as d:
        cols = {
            "fpa/ref": r.array("theta_ref_rad") * DEG,
            "fpa/delayed": r.array("theta_delayed_rad") * DEG,
            "fpa/predicted": r.array("theta_pred_rad") * DEG,
            "fpa/truth": r.truth_array("gamma_rad") * DEG,
            "ny/delayed": r.array("n_y_delayed_g"),
            "ny/predicted": r.array("n_y_pred_g"),
            "ny/truth": r.truth_array("n_y_g") - 1.0,
            "ctrl/s": r.array("s"),
            "ctrl/lambda_hat": r.array("lambda_hat"),
            "ctrl/n_yc": r.array("u_g") + 1.0,
            "link/uplink_s": np.full_like(t, up),
            "link/downlink_s": np.full_like(t, down),
            "link/telemetry_age_s": r.array("telemetry_age_s"),
        }
        for path_, values in cols.items():
            d.log_columns(path_, t, values)
        d.log_event(0.0, f"lockstep simulation {r.config.file.name}: {r.config.file.controller.kind} / "
                         f"{r.config.file.predictor.kind}, uplink {up} s, downlink {down} s")
        if r.stopped_early:
            d.log_event(float(t[-1]), f"simulation stopped: {r.stopped_early}", level="ERROR")
