"""Smith and filtered-Smith predictors: a delay-free model flown beside the vehicle.

The model x_m is driven by the commands the station sent, each acting one uplink delay after
it was sent, exactly as the vehicle receives them. The prediction for now + uplink is

    Smith:           x̂ = x_m(now + up) + e,        e = x(t_meas) − x_m(t_meas)
    filtered Smith:  x̂ = x_m(now + up) + [ê_θ + (g/V)·h·ê_n,  ê_n],   ê = low-pass(e)

where h = age + up is the horizon. On the linear plant started at the model's state e ≡ 0 and
both equal the history predictor (tested). They differ in what they do with a mismatch e:
Smith adds it unchanged, which for the integrating γ channel leaves the γ ramp that a
constant load mismatch e_n drives across the horizon out of the prediction (the Smith
predictor's steady offset on integrating plants); the filtered form extrapolates that ramp,
(g/V)·h·ê_n, and passes the mismatch through a first-order filter (time constant
``filter_tc_s``, default the model's T̄) so the unmodelled CAS dynamics do not enter the
command at full bandwidth (Normey-Rico & Camacho's filtered Smith for integrating plants, in
state form). Pure: time comes in as arguments.
"""

from __future__ import annotations

import bisect
import math
from typing import NamedTuple

import numpy as np

from rps_gcs.prediction.history import CommandHistory
from rps_gcs.prediction.linear_model import LinearModel, RunCache, StepCache, transition
from rps_gcs.prediction.predictor import Prediction, propagate

PRUNE_AFTER = 64  # _advance drops its oldest states once more than this many are past keep_s (amortised)


class SmithGains(NamedTuple):
    filtered: float  # 1.0: the filtered form, 0.0: plain Smith
    filter_tc_s: float
    a01: float  # the model's A[0, 1], g/V: the gamma ramp a load mismatch drives

    @classmethod
    def of(cls, model: LinearModel, filtered: bool, filter_tc_s: float) -> "SmithGains":
        return cls(1.0 if filtered else 0.0, filter_tc_s, float(model.A[0, 1]))


class SmithState(NamedTuple):
    e0: float  # the filtered mismatch (theta, n_y)
    e1: float
    t_last: float  # the last prediction's time
    started: float  # 1.0 once a prediction was made

    @classmethod
    def initial(cls) -> "SmithState":
        return cls(0.0, 0.0, 0.0, 0.0)


def smith_step(g: SmithGains, st: SmithState, xt0: float, xt1: float, xm0: float, xm1: float, theta: float,
               n_y: float, now: float, h: float) -> tuple[float, float, SmithState]:
    """(theta, n_y) predicted for now + uplink from the model's state there (xt) and at the
    measurement (xm), the measured (theta, n_y) and the horizon h; the new state. Arithmetic only
    (the fast engine compiles it: rps_sim.fast.laws)."""
    e0, e1 = theta - xm0, n_y - xm1
    if g.filtered == 0.0:
        return xt0 + e0, xt1 + e1, SmithState(st.e0, st.e1, now, 1.0)
    f0, f1 = st.e0, st.e1
    if st.started == 0.0:
        f0, f1 = e0, e1
    elif now > st.t_last:
        k = 1.0 - math.exp(-(now - st.t_last) / g.filter_tc_s)
        f0, f1 = f0 + (e0 - f0) * k, f1 + (e1 - f1) * k
    return xt0 + (f0 + g.a01 * h * f1), xt1 + f1, SmithState(f0, f1, now, 1.0)


class SmithPredictor:
    def __init__(self, model: LinearModel, horizon_s: float, uplink_s: float, filtered: bool = False,
                 filter_tc_s: float | None = None, keep_s: float = 10.0):
        if not 0.0 <= uplink_s <= horizon_s:
            raise ValueError("uplink_s must lie in [0, horizon_s]")
        self.kind = "filtered_smith" if filtered else "smith"
        self.model = model
        self.horizon_s, self.uplink_s = horizon_s, uplink_s
        self.Phi, self.Theta = transition(model.A, horizon_s)  # reported in metrics, as for the others
        self.filtered = filtered
        self.filter_tc_s = model.T_s if filter_tc_s is None else filter_tc_s
        if self.filter_tc_s <= 0:
            raise ValueError("filter_tc_s must be > 0")
        self.keep_s = max(keep_s, 2.0 * horizon_s)
        self.step_cache, self.run_cache = StepCache(model), RunCache(model)
        self.gains = SmithGains.of(model, filtered, self.filter_tc_s)
        self.state = SmithState.initial()
        self._tau: list[float] = []  # model time (vehicle action time) of each stored state
        self._x: list[np.ndarray] = []

    def model_state(self, t_s: float, history: CommandHistory, up: float) -> np.ndarray:
        """x_m at vehicle time t_s: from the newest stored state at or before t_s through the
        commands acting in between (each sent ``up`` earlier). Before the first stored state the
        model starts at rest when the oldest command kept was sent (u = 0 holds it there)."""
        i = bisect.bisect_right(self._tau, t_s) - 1
        if i >= 0:
            return propagate(self._x[i], history.segments(self._tau[i] - up, t_s - up), self.step_cache,
                             self.run_cache)
        t0 = history.first_record_s
        if t0 is None or t_s - up <= t0:
            return np.zeros(2)
        return propagate(np.zeros(2), history.segments(t0, t_s - up), self.step_cache, self.run_cache)

    def _advance(self, tau: float, history: CommandHistory, up: float) -> np.ndarray:
        x = self.model_state(tau, history, up)
        if not self._tau or tau > self._tau[-1]:
            self._tau.append(tau)
            self._x.append(x)
            cut = bisect.bisect_right(self._tau, tau - self.keep_s)
            if cut > PRUNE_AFTER:
                del self._tau[:cut]
                del self._x[:cut]
        return x

    def predict(self, theta_rad: float, n_y_g: float, age_s: float, now_s: float,
                history: CommandHistory, uplink_s: float | None = None) -> Prediction:
        up = self.uplink_s if uplink_s is None else uplink_s
        t_meas = now_s - age_s
        x_target = self._advance(now_s + up, history, up)
        x_meas = self.model_state(t_meas, history, up)
        h = age_s + up
        x0, x1, self.state = smith_step(self.gains, self.state, float(x_target[0]), float(x_target[1]),
                                        float(x_meas[0]), float(x_meas[1]), theta_rad, n_y_g, now_s, h)
        return Prediction(x0, x1, h)
