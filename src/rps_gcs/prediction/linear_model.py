"""The station's linear model, eq. (7), and its transition matrices, eqs. (10)-(11).

x = [theta, n_y]: flight-path angle [rad] and *incremental* normal load [g] (n_y - 1; the
paper starts from n_y0 = 0 g). u = incremental normal-load command [g].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm

from rps_gcs.constants import G_MPS2


@dataclass(frozen=True)
class LinearModel:
    """dx/dt = A x + B u with A = [[g sin(theta0)/V, g/V], [0, -1/T]], B = [0, 1/T]."""

    A: np.ndarray
    B: np.ndarray
    V_mps: float
    T_s: float
    theta0_rad: float

    @staticmethod
    def paper(V_mps: float, T_s: float, theta0_rad: float = 0.0, g_mps2: float = G_MPS2) -> "LinearModel":
        if V_mps <= 0 or T_s <= 0:
            raise ValueError("V_mps and T_s must be > 0")
        A = np.array([[g_mps2 * math.sin(theta0_rad) / V_mps, g_mps2 / V_mps], [0.0, -1.0 / T_s]])
        B = np.array([0.0, 1.0 / T_s])
        return LinearModel(A, B, V_mps, T_s, theta0_rad)


def transition(A: np.ndarray, tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Phi = e^{A tau} and Theta = integral_0^tau e^{A s} ds, from one augmented exponential.

    Van Loan: expm([[A, I], [0, 0]] * tau) = [[Phi, Theta], [0, I]]. Valid for singular A
    (the paper's A at theta0 = 0), where eq. (10)'s A^{-1}(e^{A tau} - I) cannot be evaluated."""
    if tau_s < 0:
        raise ValueError(f"tau_s must be >= 0, got {tau_s}")
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = A
    M[:n, n:] = np.eye(n)
    E = expm(M * tau_s)
    return E[:n, :n].copy(), E[:n, n:].copy()


class StepGains(NamedTuple):
    """One exact step of a two-state linear system: x' = Phi x + gam u."""

    phi00: float
    phi01: float
    phi10: float
    phi11: float
    gam0: float
    gam1: float

    @classmethod
    def of(cls, phi: np.ndarray, gam: np.ndarray) -> "StepGains":
        (p00, p01), (p10, p11) = phi
        return cls(float(p00), float(p01), float(p10), float(p11), float(gam[0]), float(gam[1]))


def linear_step(g: StepGains, x0: float, x1: float, u: float) -> tuple[float, float]:
    """Phi x + gam u. Arithmetic only (the fast engine compiles it)."""
    return g.phi00 * x0 + g.phi01 * x1 + g.gam0 * u, g.phi10 * x0 + g.phi11 * x1 + g.gam1 * u


class StepCache:
    """(Phi, Theta @ B) for durations, as plain floats, for durations rounded to ``quantum_s``.

    The history predictor applies many equal steps (the control period) and one partial step
    per prediction whose length is arbitrary; rounding it to 10 µs (an error of at most 5 µs
    of model time) lets every exponential be computed once and bounds the cache."""

    def __init__(self, model: LinearModel, max_entries: int = 8192, quantum_s: float = 1e-5):
        self.model = model
        self._cache: dict[int, tuple[float, float, float, float, float, float]] = {}
        self._max = max_entries
        self.quantum_s = quantum_s

    def get(self, dt_s: float) -> tuple[float, float, float, float, float, float]:
        key = round(dt_s / self.quantum_s)
        entry = self._cache.get(key)
        if entry is None:
            phi, theta = transition(self.model.A, key * self.quantum_s)
            gam = theta @ self.model.B
            entry = (phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1], float(gam[0]), float(gam[1]))
            if len(self._cache) >= self._max:
                self._cache.clear()
            self._cache[key] = entry
        return entry


class RunCache:
    """For n equal steps of dt: Phi(dt)^n and the weights W_j = Phi(dt)^(n-1-j) Theta(dt) B,
    so a run of commands u_0..u_{n-1} adds W^T u in one product (the history predictor's
    inner loop, flattened)."""

    def __init__(self, model: LinearModel, max_keys: int = 64):
        self.model = model
        self._runs: dict[int, tuple[list[np.ndarray], np.ndarray]] = {}
        self._max = max_keys

    def get(self, dt_s: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(Phi(dt)^n, W) with W of shape (n, 2)."""
        key = round(dt_s * 1e6)
        entry = self._runs.get(key)
        if entry is None or len(entry[0]) <= n:
            phi, theta = transition(self.model.A, key * 1e-6)
            gam = theta @ self.model.B
            size = max(2 * n, 64)
            powers = [np.eye(2)]
            for _ in range(size):
                powers.append(phi @ powers[-1])
            # weights for the last ``size`` steps: W_rev[i] = Phi^i gam, newest step first
            w_rev = np.array([P @ gam for P in powers[:-1]])
            if len(self._runs) >= self._max:
                self._runs.clear()
            entry = (powers, w_rev)
            self._runs[key] = entry
        powers, w_rev = entry
        return powers[n], w_rev[n - 1::-1]

    def table(self, dt_s: float, n: int) -> tuple[list[np.ndarray], np.ndarray]:
        """(Phi(dt)^k for k = 0..size, W_rev) with size >= n: the whole entry get() reads
        (W_rev[k] = Phi^k Theta B, newest step first)."""
        self.get(dt_s, n)
        return self._runs[round(dt_s * 1e6)]
