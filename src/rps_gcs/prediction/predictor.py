"""The predictor in three forms: ``paper`` (eq. 12 read literally), ``history`` (the full
command history over the delay window), ``none`` (the delayed telemetry as received).

All forms answer the same question: given the latest telemetry ``x`` and how old it is,
what will the state be when the command computed now reaches the vehicle (now + uplink)?
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from rps_gcs.prediction.history import CommandHistory
import numpy as np

from rps_gcs.prediction.linear_model import LinearModel, RunCache, StepCache, StepGains, linear_step, transition

PredictorKind = Literal["paper", "history", "none"]


@dataclass(frozen=True)
class Prediction:
    theta_rad: float
    n_y_g: float  # incremental
    horizon_s: float  # from the measurement instant to the predicted instant


class Predictor:
    def __init__(self, kind: PredictorKind, model: LinearModel, horizon_s: float, uplink_s: float):
        """``horizon_s`` is the paper's tau_d (uplink + downlink); ``uplink_s`` its uplink part."""
        if kind not in ("paper", "history", "none"):
            raise ValueError(f"unknown predictor kind {kind!r}")
        if not 0.0 <= uplink_s <= horizon_s:
            raise ValueError("uplink_s must lie in [0, horizon_s]")
        self.kind = kind
        self.model = model
        self.horizon_s = horizon_s
        self.uplink_s = uplink_s
        self.Phi, self.Theta = transition(model.A, horizon_s)
        if not (np.isfinite(self.Phi).all() and np.isfinite(self.Theta).all()):
            raise ValueError(f"the model gives a non-finite Phi/Theta over {horizon_s} s (T_bar_s, V_mps?)")
        self.paper_step = StepGains.of(self.Phi, self.Theta @ model.B)  # eq. (12)'s x -> Phi x + Theta B u
        self.step_cache = StepCache(model)
        self.run_cache = RunCache(model)

    def predict(self, theta_rad: float, n_y_g: float, age_s: float, now_s: float,
                history: CommandHistory, uplink_s: float | None = None) -> Prediction:
        """``age_s``: how long ago (station clock) the sample was measured, as far as the
        station knows; ``now_s``: the station time of this control tick; ``uplink_s``: the
        uplink delay to predict across (default: the configured one)."""
        if self.kind == "none":
            return Prediction(theta_rad, n_y_g, 0.0)
        up = self.uplink_s if uplink_s is None else uplink_s
        t_meas = now_s - age_s
        if self.kind == "paper":
            # Eq. (12): x(t) and u(t), the command acting on the vehicle when x was measured,
            # i.e. the one sent an uplink delay before the measurement; fixed Phi, Theta.
            u = history.value_at(t_meas - up)
            return Prediction(*linear_step(self.paper_step, theta_rad, n_y_g, u), self.horizon_s)
        # History: integrate the model from the measurement instant to now + uplink with the
        # commands that act on the vehicle in that window (sent one uplink delay earlier).
        segs = history.segments(t_meas - up, now_s)
        x = propagate(np.array([theta_rad, n_y_g]), segs, self.step_cache, self.run_cache)
        return Prediction(float(x[0]), float(x[1]), age_s + up)


def propagate(x: np.ndarray, segs: list[tuple[float, float]], steps: StepCache, runs: RunCache) -> np.ndarray:
    """The model's exact state after the piecewise-constant commands ``segs`` [(duration_s, u)]."""
    i, n = 0, len(segs)
    while i < n:  # group runs of equal durations (the control period) into one product
        dt = segs[i][0]
        key = round(dt * 1e6)
        j = i + 1
        while j < n and round(segs[j][0] * 1e6) == key:
            j += 1
        if j - i >= 4:
            P, W = runs.get(dt, j - i)
            x = P @ x + W.T @ np.fromiter((u for _, u in segs[i:j]), float, j - i)
        else:
            for dt_k, u in segs[i:j]:
                p11, p12, p21, p22, g1, g2 = steps.get(dt_k)
                x = np.array([p11 * x[0] + p12 * x[1] + g1 * u, p21 * x[0] + p22 * x[1] + g2 * u])
        i = j
    return x
