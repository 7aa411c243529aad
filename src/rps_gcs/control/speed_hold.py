"""The station's own airspeed hold: a thrust command for autopilots that take one (pure).

Why it exists: with SET_ATTITUDE_TARGET's throttle ignored, ArduPlane's TECS keeps the throttle
and holds the guided waypoint's *altitude*; when the station forces a climb through the pitch
angle, TECS sees the energy rise and cuts power, and the airspeed bleeds (measured on SITL:
22 -> 11-14 m/s in 30 s, docs/real-autopilot.md). Flying the flight path is the station's job,
so the energy is too:

    thrust = trim + k_climb * sin(gamma) + k_p * (V_trim - V) + integral(k_i * (V_trim - V))

``gamma`` is the flight-path angle the station predicts for the command's arrival (the climb
the thrust must pay for, known before the airspeed shows it), ``V`` the latest measured
airspeed. The integrator stops while the output is saturated (conditional integration), so a
long full-throttle climb does not wind it up.
"""

from __future__ import annotations

import math

from pydantic import Field, model_validator

from rps_gcs.config_base import ConfigModel


class SpeedHoldParams(ConfigModel):
    V_trim_mps: float = Field(22.0, gt=0, le=400.0)
    trim_thrust: float = Field(0.5, ge=0, le=1.0, description="thrust 0..1 at V_trim in level flight")
    k_climb: float = Field(1.5, ge=0, le=10.0, description="thrust per unit sin(gamma)")
    k_p_per_mps: float = Field(0.05, ge=0, le=1.0)
    k_i_per_mps_s: float = Field(0.02, ge=0, le=1.0)
    thrust_min: float = Field(0.0, ge=0, lt=1.0, description="0..1, < thrust_max")
    thrust_max: float = Field(1.0, gt=0, le=1.0, description="0..1")

    @model_validator(mode="after")
    def _thrust_order(self) -> "SpeedHoldParams":
        if not self.thrust_min < self.thrust_max:
            raise ValueError(f"thrust_min: must lie in [0, thrust_max), got {self.thrust_min}")
        return self


class SpeedHold:
    def __init__(self, params: SpeedHoldParams):
        self.p = params
        self.integral = 0.0
        self._t_last_s: float | None = None
        self.saturated = 0  # ticks at a thrust limit

    def reset(self) -> None:
        self.integral = 0.0
        self._t_last_s = None

    def update(self, now_s: float, airspeed_mps: float | None, gamma_rad: float) -> float:
        """Thrust 0..1 for this tick. Without a finite airspeed (none measured yet, or a bad
        sample) the feed-forward alone flies and the integrator holds."""
        p = self.p
        if not math.isfinite(gamma_rad):
            gamma_rad = 0.0
        ff = p.trim_thrust + p.k_climb * math.sin(gamma_rad)
        dt = 0.0 if self._t_last_s is None else min(max(now_s - self._t_last_s, 0.0), 0.2)
        self._t_last_s = now_s
        if airspeed_mps is None or not math.isfinite(airspeed_mps):
            return min(max(ff + self.integral, p.thrust_min), p.thrust_max)
        err = p.V_trim_mps - airspeed_mps
        raw = ff + p.k_p_per_mps * err + self.integral
        if p.thrust_min < raw < p.thrust_max or (raw >= p.thrust_max) != (err > 0):
            self.integral += p.k_i_per_mps_s * err * dt  # integrate unless it pushes further into a limit
        out = ff + p.k_p_per_mps * err + self.integral
        if not p.thrust_min <= out <= p.thrust_max:
            self.saturated += 1
        return min(max(out, p.thrust_min), p.thrust_max)
