"""A made-up but plausible HUD frame, for what draws or logs HUD frames without a flight
(tests/gcs/test_display.py, bench/hud_cost.py)."""

from __future__ import annotations

import math


def synthetic_frame(k: int, rate_hz: float):
    from rps_gcs.display.hud_geometry import HudFrame

    t = k / rate_hz
    g = 0.15 * math.sin(0.5 * t)
    return HudFrame(t, g, pitch_rad=g + 0.05, roll_rad=0.1 * math.sin(0.2 * t),
                    gamma_pred_rad=0.15 * math.sin(0.5 * t + 0.25), gamma_cmd_rad=0.15,
                    n_y_g=1.0 + 0.3 * math.cos(0.5 * t), n_yc_g=1.2, airspeed_mps=246.0 + math.sin(t),
                    altitude_m=8000.0 + 30.0 * t, rtt_s=0.5, horizon_s=0.5, loss=0.01, age_s=0.26, silence_s=0.01,
                    engaged=True, position_enu_m=(0.0, 246.0 * t, 8000.0 + 30.0 * t), speed_mps=246.0)
