"""n_yc as a pitch ANGLE, for autopilots that take an attitude (ArduPlane GUIDED, PX4 attitude
OFFBOARD): the carrier's pitch rate q = g (n_yc - cos(gamma)) / V (wings level) integrated,
theta_cmd <- theta_cmd + q dt, starting from the measured pitch, clamped to the pitch limits and
to within ``max_lead_rad`` of the latest measured pitch (anti-windup). Pure: time is passed in."""

from __future__ import annotations

import math

from rps_gcs.adapters.base import VehicleView
from rps_gcs.adapters.envelope import PitchLimits
from rps_gcs.mavlink.carrier import n_yc_to_pitch_rate
from rps_gcs.mavlink.finite import finite

MAX_GAP_S = 0.2  # a longer gap between commands is not integrated


def pitch_quaternion(theta_rad: float) -> list[float]:
    """(w, x, y, z) of roll 0, pitch theta, yaw 0."""
    return [math.cos(0.5 * theta_rad), 0.0, math.sin(0.5 * theta_rad), 0.0]


class PitchIntegrator:
    def __init__(self):
        self.theta_cmd_rad: float | None = None
        self._t_last_s: float | None = None
        self.clamped = 0  # commands cut by the pitch limits or the lead bound
        self.rejected_nonfinite = 0  # ticks with a non-finite input

    def reset(self) -> None:
        self.theta_cmd_rad = None
        self._t_last_s = None

    def step(self, now_s: float, n_yc_g: float, view: VehicleView, limits: PitchLimits,
             recovery_rad: float | None = None) -> float | None:
        """The integrated, bounded pitch angle for this tick; None until a pitch was measured (or
        when an input is not finite: nothing is better than a NaN on the wire). ``recovery_rad``:
        the stall recovery's pitch, flown instead of the station's while it is set."""
        if not finite(view.pitch_rad, view.roll_rad, view.gamma_rad, view.speed_mps) or view.speed_mps <= 0:
            self.rejected_nonfinite += view.pitch_rad is not None
            return None
        if recovery_rad is not None:
            theta = max(recovery_rad, limits.min_rad)
        elif self.theta_cmd_rad is None:
            theta = view.pitch_rad
        else:
            dt = min(max(now_s - self._t_last_s, 0.0), MAX_GAP_S)
            # the carrier at the attitude the adapter commands (wings level), not at the measured bank:
            # that one is a downlink old, and while rolling out of a turn it read as a pitch-up
            q = n_yc_to_pitch_rate(n_yc_g, view.speed_mps, view.gamma_rad, 0.0) if finite(n_yc_g) else 0.0
            self.rejected_nonfinite += not finite(n_yc_g)
            theta = self.theta_cmd_rad + q * dt
        lo = max(limits.min_rad, view.pitch_rad - limits.max_lead_rad)
        hi = min(limits.max_rad, view.pitch_rad + limits.max_lead_rad)
        if not lo <= theta <= hi and recovery_rad is None:
            self.clamped += 1
        theta = min(max(theta, lo), hi)
        self.theta_cmd_rad, self._t_last_s = theta, now_s
        return theta
