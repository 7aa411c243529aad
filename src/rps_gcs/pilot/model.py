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
from dataclasses import dataclass
from typing import Literal, NamedTuple

from pydantic import Field

from rps_gcs.config_base import ConfigModel
from rps_gcs.constants import G_MPS2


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


class PilotGains(NamedTuple):
    """The sampled crossover pilot's numbers as floats (``integrate``, ``quickened``: 1.0 or 0.0),
    for crossover_step and pilot_error. ``delay_ticks``: τ_e/dt; ``line_len``: the delay line's
    length (ceil(τ_e/dt) + 2 past errors); ``lag_a``: e^{-dt/T_I} (0 without a lag)."""

    gain: float
    lead_s: float
    integrate: float
    lag_s: float
    lag_a: float
    delay_ticks: float
    line_len: float
    dt_s: float
    output_limit: float
    quickened: float

    @classmethod
    def of(cls, p: PilotModelParams, eq: Equalisation, dt_s: float) -> "PilotGains":
        n = p.effective_delay_s / dt_s
        return cls(eq.gain, eq.lead_s, float(eq.integrate), p.lag_s, math.exp(-dt_s / p.lag_s) if p.lag_s > 0 else 0.0,
                   n, float(int(math.ceil(n)) + 2), dt_s, p.output_limit, float(p.looks_at == "quickened"))


class PilotState(NamedTuple):
    """What the pilot carries from tick to tick besides its delay line: the line's oldest slot
    (``head``, an index), the previous delayed error (the backward-difference lead), the lag
    filter's state, the integrator and the last output."""

    head: float
    prev: float
    lag: float
    integ: float
    output: float

    @classmethod
    def initial(cls) -> "PilotState":
        return cls(0.0, 0.0, 0.0, 0.0, 0.0)


def crossover_step(g: PilotGains, st: PilotState, line, error: float) -> tuple[float, PilotState]:
    """(the stick for this tick, the new state) from the error the pilot sees now. ``line``: the
    delay line, ``line_len`` past errors in a ring that is never shifted (the oldest at ``head``;
    all 0 at the start), written here. Arithmetic only (the fast engine compiles it:
    rps_sim.fast.laws)."""
    n_line = int(g.line_len)
    head = int(st.head)
    line[head] = error  # the newest replaces the oldest: the line moves on by one
    head = head + 1 if head + 1 < n_line else 0
    i = n_line - 1 - g.delay_ticks  # the error τ_e ago, between two entries (linear interpolation)
    lo = int(math.floor(i))
    f = i - lo
    e = line[(head + lo) % n_line] * (1.0 - f) + line[(head + min(lo + 1, n_line - 1)) % n_line] * f
    lag = st.lag
    if g.lag_s > 0:  # (T_L s + 1)/(T_I s + 1) = T_L/T_I + (1 - T_L/T_I)/(T_I s + 1)
        r = g.lead_s / g.lag_s
        lag = g.lag_a * lag + (1.0 - g.lag_a) * e
        shaped = r * e + (1.0 - r) * lag
    else:
        shaped = e + g.lead_s * (e - st.prev) / g.dt_s
    lim = g.output_limit
    integ = st.integ
    if g.integrate != 0.0:
        integ = min(max(integ + g.gain * shaped * g.dt_s, -lim), lim)
        out = integ
    else:
        out = min(max(g.gain * shaped, -lim), lim)
    return out, PilotState(float(head), e, lag, integ, out)


def pilot_error(g: PilotGains, target_rad: float, delayed_rad: float, quickened_rad: float) -> float:
    """The error the pilot flies: the target minus the marker it looks at (0 when that marker
    is not finite). Arithmetic only (compiled by rps_sim.fast.laws)."""
    shown = quickened_rad if g.quickened != 0.0 else delayed_rad
    return target_rad - shown if math.isfinite(shown) else 0.0


class CrossoverPilot:
    """Y_p = K_p (T_L s + 1)/(T_I s + 1) e^{-τ_e s} [· 1/s], sampled every ``dt_s``.

    The delay is a line of past errors read with linear interpolation (τ_e need not be a
    multiple of dt); the lead/lag is exact for a piecewise-linear error when T_I > 0 (ZOH of
    the lag part), a backward difference when T_I = 0; the integrator stops at the limit.
    The step is crossover_step's (written once: the fast engine compiles the same function)."""

    def __init__(self, p: PilotModelParams, eq: Equalisation, dt_s: float):
        self.p, self.eq, self.dt_s = p, eq, dt_s
        self.gain, self.lead_s = eq.gain, eq.lead_s
        self.gains = PilotGains.of(p, eq, dt_s)
        self.state = PilotState.initial()
        self.line = [0.0] * int(self.gains.line_len)

    @property
    def output(self) -> float:
        return self.state.output

    def step(self, error: float) -> float:
        """Take the error the pilot sees now; return the stick for this tick."""
        out, self.state = crossover_step(self.gains, self.state, self.line, error)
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
        target = self.target.x_c
        self.target.step(raw_target_rad)
        self.error = pilot_error(self.core.gains, target, delayed_rad, quickened_rad)
        return self.core.step(self.error)
