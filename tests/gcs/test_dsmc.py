"""DSMC's two corrections no closed-loop number pins: the integral held while the command is at a
limit (anti-windup), and the angle rate re-linearised at the current γ. Pure cores: the plant is
the station's own model (plus the cos γ term where that is the point), stepped exactly or by RK4,
so every number is deterministic and each test fails when its correction is taken out."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest

from rps_gcs.config.schema import ControllerConfig, PredictorConfig, ReferenceConfig
from rps_gcs.control.dsmc import Dsmc, DsmcParams
from rps_gcs.pilot.reference import ProfileParams
from rps_gcs.constants import G_MPS2
from rps_gcs.prediction.linear_model import LinearModel, transition
from rps_gcs.station import Station, Telemetry

V, T, H = 246.0, 0.28, 0.01  # the paper's airspeed and lag, the 100 Hz control period
STEP = 0.35  # rad, the default profile's amplitude


def fly_dsmc_at_a_limit(u_max_g: float, duration_s: float) -> np.ndarray:
    """DSMC on the exact linear plant, fed the true state, a 0.35 rad step from level flight with
    no prefilter: rows (theta, u unlimited, e, integral before, integral after)."""
    model = LinearModel.paper(V, T)
    dsmc = Dsmc(DsmcParams(), model, -3.0, u_max_g)
    Phi, Theta = transition(model.A, H)
    gamma_u = Theta @ model.B
    x, rows = np.zeros(2), []
    for _ in range(round(duration_s / H)):
        before = dsmc.integral
        out = dsmc.update(x[0], x[1], STEP, 0.0, H)
        rows.append((x[0], out.u_g, x[0] - STEP, before, out.integral))
        x = Phi @ x + gamma_u * min(max(out.u_g, -3.0), u_max_g)
    return np.array(rows)


def test_dsmc_holds_its_integral_at_the_n_yc_limit_and_barely_overshoots_after():
    """At a 2 g limit the step holds the command there for ~4 s. The integral must not move
    while it is (the error would wind it to ~-0.6 rad s, 15 g of surface); after the limit lets
    go the angle overshoots by 0.007 rad (measured; 0.23 rad with the guard removed)."""
    rows = fly_dsmc_at_a_limit(2.0, 12.0)
    theta, u, e, before, after = rows.T
    held = (u > 2.0) & (e < 0)
    assert held.sum() * H > 3.0  # the limit is reached, and for a while
    assert np.array_equal(after[held], before[held])
    assert not held[-100:].any() and abs(theta[-1] - STEP) < 1e-3  # released, and settled
    assert theta.max() - STEP < 0.02


def fly_station_at_a_limit(u_max_g: float, duration_s: float, up_s: float = 0.1, down_s: float = 0.1):
    """Station (controller dsmc, history predictor, 100 Hz) through a fixed link flying the exact
    linear plant: the default step profile from 1 s. Rows (theta true, u unlimited, theta
    predicted, theta_c, integral before, integral after)."""
    ctrl = ControllerConfig(kind="dsmc", n_yc_max_g=u_max_g)
    ref = ReferenceConfig(profile=ProfileParams(kind="step", amplitude_rad=STEP, start_s=1.0))
    st = Station(ctrl, PredictorConfig(V_mps=V, T_bar_s=T), ref, 1.0 / H, up_s, down_s)
    Phi, Theta = transition(st.model.A, H)
    gamma_u = Theta @ st.model.B
    x = np.zeros(2)
    uplink, downlink, rows = deque([0.0] * round(up_s / H)), deque(), []
    for k in range(round(duration_s / H)):
        t = k * H
        downlink.append(Telemetry(t, t + down_s, x[0], x[1] + 1.0))
        while downlink and downlink[0].t_arrival_s <= t + 1e-9:
            st.ingest(downlink.popleft())
        before = st.dsmc.integral
        tick = st.tick(t)
        rows.append((x[0], tick.u_unlimited_g, tick.theta_pred_rad, tick.theta_c_rad, before, st.dsmc.integral))
        uplink.append(tick.u_g)
        x = Phi @ x + gamma_u * uplink.popleft()
    return np.array(rows)


def test_station_with_dsmc_held_at_n_yc_max_keeps_its_integral_and_does_not_overshoot():
    """Through Station (controller.kind = "dsmc") with n_yc_max_g = 1: the prefiltered step holds
    the command at the limit for ~8 s. The integral stays put while it is, and the angle then
    overshoots by 0.003 rad (measured; 0.19 rad with the anti-windup guard removed)."""
    rows = fly_station_at_a_limit(1.0, 20.0)
    theta, u, theta_pred, theta_c, before, after = rows.T
    held = (u > 1.0) & (theta_pred < theta_c)
    assert held.sum() * H > 5.0
    assert np.array_equal(after[held], before[held])
    assert theta.max() - STEP < 0.02 and abs(theta[-1] - STEP) < 2e-3


def rk4_step(x: np.ndarray, u: float, h: float, n: int = 4) -> np.ndarray:
    """The first-order plant with the cos γ the station's model leaves out:
    γ' = g/V·(n_y + 1 − cos γ), n_y' = (u − n_y)/T (n_y, u incremental)."""
    def f(s):
        return np.array([G_MPS2 / V * (s[1] + 1.0 - math.cos(s[0])), (u - s[1]) / T])
    dt = h / n
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@pytest.mark.parametrize("gamma_rad", [-0.3, 0.3, 0.6])
def test_dsmc_holds_a_trimmed_climb_at_nonzero_gamma_with_no_transient(gamma_rad):
    """In a steady climb the load is cos γ − 1 (incremental), which the model linearised at
    γ₀ = 0 reads as a pitch rate. The law's re-linearisation, ė = g/V·(n̂ + 1 − cos θ̂) − θ̇_c,
    sees none: the first command is the trim load exactly and the climb never moves. With
    ė = g/V·n̂ − θ̇_c instead the command is 0.025 g off at γ = 0.3 and γ departs by 3e-4 rad
    before the integral pulls it back."""
    trim = math.cos(gamma_rad) - 1.0
    dsmc = Dsmc(DsmcParams(), LinearModel.paper(V, T), -3.0, 7.0)
    x, commands, drift = np.array([gamma_rad, trim]), [], 0.0
    for _ in range(500):
        out = dsmc.update(x[0], x[1], gamma_rad, 0.0, H)
        commands.append(out.u_g)
        x = rk4_step(x, out.u_g, H)
        drift = max(drift, abs(x[0] - gamma_rad))
    assert commands[0] == pytest.approx(trim, abs=1e-12)
    assert max(abs(c - trim) for c in commands) < 1e-9
    assert drift < 1e-9
