"""A pilot model: McRuer's crossover model, pure (error in, stick out, one call per tick).

The crossover model (McRuer & Krendel, *Mathematical Models of Human Pilot Behavior*,
AGARDograph AG-188, 1974; the form as MathWorks' Aerospace Blockset "Crossover Pilot Model"
states it): whatever the controlled element Y_c, near the crossover frequency the pilot
adapts so that the open loop is

    Y_p(s) Y_c(s) ≈ ω_c e^{-τ_e s} / s,

with Y_p = K_p (T_L s + 1)/(T_I s + 1) e^{-τ_e s} (gain, lead/lag equalisation, an effective
delay). For a K/s element the pilot is a pure gain; for a K element the pilot integrates
(Y_p = K_p e^{-τ_e s}/s); for K/(s(Ts+1)) the pilot leads by T_L = T. Here:

- ``direct`` (the pilot flies n_yc): γ̇ = (g/V) Δn_y and the CAS is a lag T̄, so
  Y_c = (g/V)/(s (T̄ s + 1)): lead T_L = T̄ cancels the lag and K_p = ω_c V/g.
- SPASM between pilot and vehicle (the pilot commands γ): the closed station loop follows the
  command with unit gain at low frequency, Y_c ≈ 1 · (prefilter): the pilot integrates,
  K_p = ω_c.

The gain is set by the stated crossover frequency and the controlled element's gain K_c
(``gain_for``). With delay τ_e alone the phase margin is 90° − ω_c τ_e; a link delay τ in the
loop (the pilot looking at the delayed marker) takes ω_c τ more, so the loop oscillates
(a pilot-induced oscillation) once τ ≥ (π/2 − ω_c τ_e)/ω_c — the pilot of this model does
not lower ω_c as a delay grows (real pilots partly do: crossover regression).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Literal

from pydantic import Field

from rps_gcs.config_base import ConfigModel

G_MPS2 = 9.80665


class PilotModelParams(ConfigModel):
    """What the pilot is; the equalisation (lead, integration) follows from what is flown
    (``equalisation``), as McRuer's adaptation rule says."""

    crossover_radps: float = Field(2.5, ge=0.05, le=20.0, description="ω_c of the open loop Y_p Y_c")
    effective_delay_s: float = Field(0.25, ge=0.0, le=1.0,
                                     description="τ_e, 0.2-0.3 s (docs/results.md, the pilot model section)")
    lag_s: float = Field(0.0, ge=0.0, le=5.0, description="T_I, an extra first-order (neuromuscular) lag; 0: none")
    looks_at: Literal["delayed", "quickened"] = Field("quickened", description="the flight-path marker flown")
    output_limit: float = Field(10.0, gt=0.0, le=100.0,
                                description="|stick| limit: for an n_yc command g as an increment over 1 g "
                                            "(n_yc - 1), for a gamma command rad; the integrator stops there")


@dataclass(frozen=True)
class Equalisation:
    gain: float  # K_p
    lead_s: float  # T_L
    integrate: bool


def gain_for(p: PilotModelParams, controlled_gain: float) -> float:
    """K_p that puts the open loop's crossover at ω_c for a controlled element of gain K_c."""
    return p.crossover_radps / controlled_gain


def equalisation(p: PilotModelParams, flies: Literal["n_yc", "gamma"], V_mps: float, T_bar_s: float,
                 prefilter_omega_radps: float) -> Equalisation:
    """The crossover model's adaptation to what the pilot flies: ``n_yc`` (controller
    ``direct``: Y_c = (g/V)/(s(T̄s+1)), lead T̄, gain ω_c V/g) or ``gamma`` (a station loop
    such as SPASM follows the command through the prefilter, Y_c ≈ 1/(s/ω_n+1)²: integrate,
    lead 1/ω_n against one prefilter pole, gain ω_c)."""
    if flies == "n_yc":
        return Equalisation(gain_for(p, G_MPS2 / V_mps), T_bar_s, False)
    return Equalisation(gain_for(p, 1.0), 1.0 / prefilter_omega_radps, True)


def phase_margin_deg(p: PilotModelParams, link_delay_s: float = 0.0) -> float:
    """The crossover model's phase margin with an extra delay τ in the loop (and the lag T_I):
    90° - ω_c(τ_e + τ) - atan(ω_c T_I)."""
    w = p.crossover_radps
    return 90.0 - math.degrees(w * (p.effective_delay_s + link_delay_s) + math.atan(w * p.lag_s))


def pio_onset_delay_s(p: PilotModelParams) -> float:
    """The loop delay beyond τ_e at which the crossover model's phase margin reaches zero."""
    return max(math.radians(phase_margin_deg(p)) / p.crossover_radps, 0.0)


class CrossoverPilot:
    """Y_p = K_p (T_L s + 1)/(T_I s + 1) e^{-τ_e s} [· 1/s], sampled every ``dt_s``.

    The delay is a line of past errors read with linear interpolation (τ_e need not be a
    multiple of dt); the lead/lag is exact for a piecewise-linear error when T_I > 0 (ZOH of
    the lag part), a backward difference when T_I = 0; the integrator stops at the limit."""

    def __init__(self, p: PilotModelParams, eq: Equalisation, dt_s: float):
        self.p, self.eq, self.dt_s = p, eq, dt_s
        self.gain, self.lead_s = eq.gain, eq.lead_s
        self._n = p.effective_delay_s / dt_s
        self._line: deque[float] = deque([0.0] * (int(math.ceil(self._n)) + 2), maxlen=int(math.ceil(self._n)) + 2)
        self._prev = 0.0  # the previous delayed error (the backward-difference lead)
        self._lag = 0.0  # the lag filter's state
        self._a = math.exp(-dt_s / p.lag_s) if p.lag_s > 0 else 0.0
        self._int = 0.0
        self.output = 0.0

    def _delayed(self) -> float:
        """The error τ_e ago (the newest error is at the right end of the line)."""
        line = self._line
        i = len(line) - 1 - self._n
        lo = int(math.floor(i))
        f = i - lo
        return line[lo] * (1.0 - f) + line[min(lo + 1, len(line) - 1)] * f

    def step(self, error: float) -> float:
        """Take the error the pilot sees now; return the stick for this tick."""
        p = self.p
        self._line.append(error)
        e = self._delayed()
        if p.lag_s > 0:  # (T_L s + 1)/(T_I s + 1) = T_L/T_I + (1 - T_L/T_I)/(T_I s + 1)
            r = self.lead_s / p.lag_s
            self._lag = self._a * self._lag + (1.0 - self._a) * e
            shaped = r * e + (1.0 - r) * self._lag
        else:
            shaped = e + self.lead_s * (e - self._prev) / self.dt_s
        self._prev = e
        lim = p.output_limit
        if self.eq.integrate:
            nxt = self._int + self.gain * shaped * self.dt_s
            self._int = min(max(nxt, -lim), lim)
            out = self._int
        else:
            out = min(max(self.gain * shaped, -lim), lim)
        self.output = out
        return out


class ModelPilot:
    """The pilot flying a task through the display: the target is the reference profile
    through the prefilter (the task the HUD's reference shows), the error is the target minus
    the marker the pilot looks at (delayed: gamma as received; quickened: gamma predicted),
    as drawn on the previous tick. The output is n_yc - 1 (g) for ``flies="n_yc"``, the
    gamma command (rad) for ``flies="gamma"``."""

    def __init__(self, p: PilotModelParams, eq: Equalisation, target, dt_s: float):
        self.p = p
        self.core = CrossoverPilot(p, eq, dt_s)
        self.target = target  # a Prefilter driven by the profile (rps_gcs.pilot.reference)
        self.error = 0.0

    def step(self, raw_target_rad: float, delayed_rad: float, quickened_rad: float) -> float:
        shown = quickened_rad if self.p.looks_at == "quickened" else delayed_rad
        target = self.target.x_c
        self.target.step(raw_target_rad)
        self.error = target - shown if math.isfinite(shown) else 0.0
        return self.core.step(self.error)
