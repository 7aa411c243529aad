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
from dataclasses import dataclass


@dataclass(frozen=True)
class SpeedHoldParams:
    V_trim_mps: float = 22.0
    trim_thrust: float = 0.5  # 0..1 at V_trim in level flight
    k_climb: float = 1.5  # thrust per unit sin(gamma)
    k_p_per_mps: float = 0.05
    k_i_per_mps_s: float = 0.02
    thrust_min: float = 0.0
    thrust_max: float = 1.0

    def validate(self) -> None:
        if not 0.0 < self.V_trim_mps <= 400.0:
            raise ValueError(f"V_trim_mps: must lie in (0, 400] m/s, got {self.V_trim_mps}")
        if not 0.0 <= self.trim_thrust <= 1.0:
            raise ValueError(f"trim_thrust: must lie in [0, 1], got {self.trim_thrust}")
        if not 0.0 <= self.k_climb <= 10.0:
            raise ValueError(f"k_climb: must lie in [0, 10], got {self.k_climb}")
        if not 0.0 <= self.k_p_per_mps <= 1.0:
            raise ValueError(f"k_p_per_mps: must lie in [0, 1], got {self.k_p_per_mps}")
        if not 0.0 <= self.k_i_per_mps_s <= 1.0:
            raise ValueError(f"k_i_per_mps_s: must lie in [0, 1], got {self.k_i_per_mps_s}")
        if not 0.0 < self.thrust_max <= 1.0:
            raise ValueError(f"thrust_max: must lie in (0, 1], got {self.thrust_max}")
        if not 0.0 <= self.thrust_min < self.thrust_max:
            raise ValueError(f"thrust_min: must lie in [0, thrust_max), got {self.thrust_min}")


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
