"""Eq. (12) read implicitly: x̂ = Φ(τ̃)·x(t) + Θ(τ̃)B̄·u with u the command being computed now.

The prediction then depends on the command and the command on the prediction; the station
solves u = clip(f(x̂(u))) for its controller f (``solve_fixed_point``: Brent's method, the
arithmetic of scipy.optimize.brentq written out, so that the fast engine compiles the same
solve). The literal reading (``Predictor`` kind "paper") uses the command that was acting when
x was measured instead.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

from rps_gcs.prediction.history import CommandHistory
from rps_gcs.prediction.linear_model import LinearModel, StepGains, linear_step, transition
from rps_gcs.prediction.predictor import Prediction


class ImplicitPredictor:
    kind = "paper_implicit"

    def __init__(self, model: LinearModel, horizon_s: float, uplink_s: float):
        if not 0.0 <= uplink_s <= horizon_s:
            raise ValueError("uplink_s must lie in [0, horizon_s]")
        self.model, self.horizon_s, self.uplink_s = model, horizon_s, uplink_s
        self.Phi, self.Theta = transition(model.A, horizon_s)
        self.gamma = self.Theta @ model.B
        self.step = StepGains.of(self.Phi, self.gamma)  # x -> Phi x + Theta B u

    def at(self, theta_rad: float, n_y_g: float, u_g: float) -> Prediction:
        return Prediction(*linear_step(self.step, theta_rad, n_y_g, u_g), self.horizon_s)

    def predict(self, theta_rad: float, n_y_g: float, age_s: float, now_s: float,
                history: CommandHistory, uplink_s: float | None = None) -> Prediction:
        """The prediction at the last command sent (the solve's starting point)."""
        return self.at(theta_rad, n_y_g, history.value_at(now_s))


class FixedPointSolve(NamedTuple):
    """A solve of u = clip(command(u), lo, hi) in progress: ``u`` the command on trial (the root
    once ``phase`` is SOLVED); Brent's bracket (xpre, fpre, xblk, fblk, spre, scur) and the
    tolerance as scipy.optimize.brentq keeps them."""

    lo: float
    hi: float
    xtol: float
    phase: float  # TRY_LO, TRY_HI, BRENT, SOLVED
    u: float
    xpre: float
    fpre: float
    xblk: float
    fblk: float
    spre: float
    scur: float
    iterations: float


TRY_LO, TRY_HI, BRENT, SOLVED = 0.0, 1.0, 2.0, 3.0
RTOL = 4 * 2.220446049250313e-16  # brentq's default rtol (4 eps)
IMPLICIT_TOL = 1e-10  # the station's solve: |u - root| within it (g's root, a command in g)
MAX_ITERATIONS = 100  # brentq's default maxiter (where brentq raises, the solve stops at its estimate)


def fixed_point_start(lo: float, hi: float, xtol: float) -> FixedPointSolve:
    """A solve on [lo, hi] to ``xtol`` (absolute, plus RTOL relative): its first trial is u = lo."""
    return FixedPointSolve(lo, hi, xtol, TRY_LO, lo, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def fixed_point_next(s: FixedPointSolve, command: float) -> FixedPointSolve:
    """The solve after the controller answered ``command`` for the trial s.u: the next trial, or
    SOLVED. g(u) = u - clip(command(u)) rises from lo to hi for a feedback law (command falls,
    or grows slower than u), so the root is unique: lo when g(lo) >= 0, hi when g(hi) <= 0, else
    Brent's method between them (brent_step).

    Written as arithmetic on a NamedTuple, the caller evaluating each trial (not a callback to a
    scipy routine), because the fast engine compiles this very function (rps_sim.fast.laws) and
    numba cannot compile scipy; tests/gcs/test_smith_and_implicit.py holds it to brentq."""
    g = s.u - min(max(command, s.lo), s.hi)
    if (s.phase == TRY_LO and g >= 0) or (s.phase == TRY_HI and g <= 0):
        return FixedPointSolve(s.lo, s.hi, s.xtol, SOLVED, s.u, s.xpre, s.fpre, s.xblk, s.fblk, s.spre, s.scur,
                               s.iterations)
    if s.phase == TRY_LO:  # then hi, Brent's first iteration on [lo, hi] after it
        return FixedPointSolve(s.lo, s.hi, s.xtol, TRY_HI, s.hi, s.lo, g, 0.0, 0.0, 0.0, 0.0, 0.0)
    return brent_step(s, g)


def brent_step(s: FixedPointSolve, fcur: float) -> FixedPointSolve:
    """One iteration of scipy's brentq (scipy/optimize/Zeros/brentq.c, C. Harris), the function
    value ``fcur`` at the current estimate s.u given: the bracket [xcur, xblk] kept with
    |f(xcur)| <= |f(xblk)|, inverse quadratic (or secant) interpolation where it falls well
    inside it, bisection otherwise; SOLVED when the bracket is within the tolerance."""
    xpre, fpre, xblk, fblk, spre, scur, xcur = s.xpre, s.fpre, s.xblk, s.fblk, s.spre, s.scur, s.u
    if fpre != 0 and fcur != 0 and (fpre < 0) != (fcur < 0):
        xblk, fblk = xpre, fpre
        spre = scur = xcur - xpre
    if abs(fblk) < abs(fcur):
        xpre, xcur, xblk = xcur, xblk, xcur
        fpre, fcur, fblk = fcur, fblk, fcur
    delta = (s.xtol + RTOL * abs(xcur)) / 2
    sbis = (xblk - xcur) / 2
    if fcur == 0 or abs(sbis) < delta or s.iterations >= MAX_ITERATIONS:
        return FixedPointSolve(s.lo, s.hi, s.xtol, SOLVED, xcur, xpre, fpre, xblk, fblk, spre, scur, s.iterations)
    if abs(spre) > delta and abs(fcur) < abs(fpre):
        if xpre == xblk:  # interpolate
            stry = -fcur * (xcur - xpre) / (fcur - fpre)
        else:  # extrapolate
            dpre = (fpre - fcur) / (xpre - xcur)
            dblk = (fblk - fcur) / (xblk - xcur)
            stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
        if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):  # a good short step
            spre, scur = scur, stry
        else:
            spre = scur = sbis
    else:
        spre = scur = sbis
    xpre, fpre = xcur, fcur
    xcur = xcur + scur if abs(scur) > delta else xcur + (delta if sbis > 0 else -delta)
    return FixedPointSolve(s.lo, s.hi, s.xtol, BRENT, xcur, xpre, fpre, xblk, fblk, spre, scur, s.iterations + 1)


def solve_fixed_point(command_of: Callable[[float], float], lo: float, hi: float, tol: float = IMPLICIT_TOL) -> float:
    """The u in [lo, hi] with u = clip(command_of(u), lo, hi), to ``tol`` (fixed_point_next)."""
    s = fixed_point_start(lo, hi, tol)
    while s.phase != SOLVED:
        s = fixed_point_next(s, command_of(s.u))
    return s.u
