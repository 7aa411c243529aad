"""The lockstep closed loop linearised and sampled at the station rate: one matrix per control tick.

Pieces, each linearised by central differences of the objects the simulation itself runs:
- the plant: the vehicle (CAS included, its RK4 at the plant rate) advanced over one tick's
  plant steps from its trim at the operating flight-path angle, with the command held; the
  altitude is left out of the state (a parameter: level flight at any nearby altitude is an
  equilibrium, an eigenvalue 1 that says nothing about the loop);
- the downlink: the plant's outputs (γ, n_y) at past ticks as a shift register; the sample the
  station holds at tick k is the newest one sent at a telemetry instant j with j·h + d_down ≤ k·h;
- the predictor: exactly linear in the sample and in the command history, taken by superposition
  from ``Predictor.predict`` at the age the station computes (known horizon);
- the controller at the trim operating point with a zero reference: SPASM inside its boundary
  layer (tanh(s/ε) ≈ s/ε, the slope at s = 0) with λ̂ frozen; the LQR's and DSMC's integrals are
  states; the command limits are not active;
- the uplink: past commands as a shift register; a command sent at tick j acts from the first
  plant step at or after j·h + d_up (mid-tick when d_up is not a whole number of ticks).

The telemetry period is m ticks, so the loop is m-periodic: its growth per tick is the m-th root
of the spectral radius of the product of the m tick matrices.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from rps_gcs.prediction.history import CommandHistory
from rps_gcs.prediction.predictor import Prediction
from rps_gcs.station import Station
from rps_vehicle_emu.link.delay import EPS_S
from rps_sim.config import SimConfig
from rps_vehicle_emu.vehicle.first_order import FirstOrderVehicle
from rps_vehicle_emu.vehicle.model import ResolvedUncertainty
from rps_vehicle_emu.vehicle.trim import trim
from rps_vehicle_emu.vehicle.vehicle import Vehicle

ALTITUDE_INDEX = {Vehicle: 4, FirstOrderVehicle: 2}
CONTROLLER_STATE = {"lqr": ("lqr", "integral"), "dsmc": ("dsmc", "integral")}


@dataclass(frozen=True)
class Timing:
    h_s: float  # station period
    steps_per_tick: int
    m: int  # telemetry period in ticks
    up_ticks: int  # the uplink: n whole ticks ...
    up_steps: int  # ... and this many plant steps more (0 <= up_steps < steps_per_tick)
    sample_lag: tuple[int, ...]  # ticks between the held sample and now, per phase k mod m
    ages_s: tuple[float, ...]  # the age the station computes for it, per phase
    up_assumed_s: float  # the predictor's uplink (+ the vehicle's own dead time)


def timing(cfg: SimConfig) -> Timing:
    f = cfg.file
    rate = f.station.control_rate_hz
    spt = round(f.sim.plant_rate_hz / rate)
    dt, h = 1.0 / f.sim.plant_rate_hz, spt / f.sim.plant_rate_hz
    m_float = rate / f.sim.telemetry_rate_hz
    if abs(m_float - round(m_float)) > 1e-9 or m_float < 1:
        raise ValueError("the linear judge needs sim.telemetry_rate_hz to divide station.control_rate_hz")
    m = round(m_float)
    up_steps_total = math.ceil((f.link.uplink_delay_s - EPS_S) / dt) if f.link.uplink_delay_s > 0 else 0
    d_down = f.link.downlink_delay_s
    k0 = m * (10 + math.ceil(d_down / h))
    lags, ages = [], []
    for p in range(m):
        k = k0 + p
        j = m * math.floor((k * h - d_down + EPS_S) / (m * h))
        lags.append(k - j)
        ages.append(cfg.predictor_downlink_s + (k * h - (j * h + d_down)))
    return Timing(h, spt, m, up_steps_total // spt, up_steps_total % spt, tuple(lags), tuple(ages),
                  cfg.predictor_uplink_s + f.predictor.vehicle_delay_s)


class PlantMap:
    """The vehicle's state after n plant steps with the command held, and its outputs (γ, n_y)."""

    def __init__(self, cfg: SimConfig, gamma_op_rad: float):
        f, af = cfg.file, cfg.airframe
        unc = ResolvedUncertainty.resolve(f.uncertainty, np.random.default_rng(f.sim.seed))
        if f.vehicle.model == "nonlinear":
            tr = trim(af.params, unc, af.initial.V_mps, af.initial.H_m, gamma_op_rad)
            self.vehicle = Vehicle(af.params, unc, tr, f.sim.plant_rate_hz)
        elif f.vehicle.model == "first_order":
            v = FirstOrderVehicle(f.vehicle.first_order_T_s, af.initial.V_mps, af.initial.H_m, unc, f.sim.plant_rate_hz)
            v.gamma, v.n_y, v.n_yc_g = gamma_op_rad, math.cos(gamma_op_rad), math.cos(gamma_op_rad)
            self.vehicle = v
        else:
            raise ValueError(f"the linear judge needs the nonlinear or first_order plant, not {f.vehicle.model!r}")
        full = self._get(self.vehicle)
        self.keep = [i for i in range(len(full)) if i != ALTITUDE_INDEX[type(self.vehicle)]]
        self.x0 = np.array([full[i] for i in self.keep])
        self.u0 = self.vehicle.n_yc_g
        self.delta = 1e-6 * np.maximum(1.0, np.abs(self.x0))

    @staticmethod
    def _get(v) -> list[float]:
        return list(v.x) if isinstance(v, Vehicle) else [v.gamma, v.n_y, v.H]

    def _with(self, x: np.ndarray):
        v = copy.deepcopy(self.vehicle)
        full = self._get(v)
        for i, xi in zip(self.keep, x.tolist()):
            full[i] = xi
        if isinstance(v, Vehicle):
            v.x = full
        else:
            v.gamma, v.n_y, v.H = full
        return v

    def step(self, x: np.ndarray, u: float, n: int) -> np.ndarray:
        v = self._with(x)
        v.command(u)
        v.advance(n)
        full = self._get(v)
        return np.array([full[i] for i in self.keep])

    def output(self, x: np.ndarray) -> np.ndarray:
        s = self._with(x).sample()
        return np.array([s.gamma_rad, s.n_y_g])

    def ab(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of x' = A x + B u over n plant steps, about the trim."""
        cols = []
        for i, d in enumerate(self.delta):
            e = np.zeros(len(self.x0))
            e[i] = d
            cols.append((self.step(self.x0 + e, self.u0, n) - self.step(self.x0 - e, self.u0, n)) / (2 * d))
        du = 1e-6
        b = (self.step(self.x0, self.u0 + du, n) - self.step(self.x0, self.u0 - du, n)) / (2 * du)
        return np.array(cols).T, b

    def c(self) -> np.ndarray:
        cols = []
        for i, d in enumerate(self.delta):
            e = np.zeros(len(self.x0))
            e[i] = d
            cols.append((self.output(self.x0 + e) - self.output(self.x0 - e)) / (2 * d))
        return np.array(cols).T


def predictor_rows(station: Station, age_s: float, up_s: float, n_hist: int,
                   h_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(P, W): x̂ = P·(θ_m, n_m) + W·(u_{k-1}, ..., u_{k-n_hist}), by superposition (the predictor
    is linear in both): W's column j is the prediction after a unit command pulse sent at
    tick k-j and replaced by 0 at the next tick."""
    now = (n_hist + 2) * h_s

    def predict(theta: float, ny: float, pulse_j: int | None) -> np.ndarray:
        hist = CommandHistory(0.0, keep_s=1e9)
        if pulse_j is not None:
            hist.record(now - pulse_j * h_s, 1.0)
            hist.record(now - (pulse_j - 1) * h_s, 0.0)
        p = station.predictor.predict(theta, ny, age_s, now, hist, up_s)
        return np.array([p.theta_rad, p.n_y_g])

    P = np.array([predict(1.0, 0.0, None), predict(0.0, 1.0, None)]).T
    W = np.array([predict(0.0, 0.0, j) for j in range(1, n_hist + 1)]).T
    return P, W


def controller_rows(station: Station, x_op: np.ndarray, theta_c: float, lambda_hat: float | None):
    """(Kx, Kz, Az, Bz): u = Kx·x̂ + Kz·z, z' = Az·z + Bz·x̂ about x̂ = x_op, the reference held
    at ``theta_c``."""
    kind = station.ctrl_cfg.kind
    attr = CONTROLLER_STATE.get(kind)
    if station.spasm is not None and lambda_hat is not None:
        station.spasm.lambda_hat = lambda_hat

    def f(xh: np.ndarray, z: np.ndarray) -> tuple[float, np.ndarray]:
        st = copy.deepcopy(station)
        if attr is not None:
            setattr(getattr(st, attr[0]), attr[1], float(z[0]))
        u = st.command(Prediction(float(xh[0]), float(xh[1]), 0.0), theta_c, 0.0, 0.0)[0]
        z_next = np.array([getattr(getattr(st, attr[0]), attr[1])]) if attr is not None else np.zeros(0)
        return u, z_next

    nz = 1 if attr is not None else 0
    z0, d = np.zeros(nz), 1e-6
    Kx, Bz = np.zeros(2), np.zeros((nz, 2))
    for i in range(2):
        e = np.zeros(2)
        e[i] = d
        (up, zp), (um, zm) = f(x_op + e, z0), f(x_op - e, z0)
        Kx[i] = (up - um) / (2 * d)
        Bz[:, i] = (zp - zm) / (2 * d)
    Kz, Az = np.zeros(nz), np.zeros((nz, nz))
    if nz:
        (up, zp), (um, zm) = f(x_op, z0 + d), f(x_op, z0 - d)
        Kz[0] = (up - um) / (2 * d)
        Az[:, 0] = (zp - zm) / (2 * d)
    return Kx, Kz, Az, Bz
