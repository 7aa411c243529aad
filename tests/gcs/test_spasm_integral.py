"""SPASM's integral action (controller.spasm.k_i): the paper's law keeps a steady angle error
wherever its prediction or its equilibrium is biased (a load read with a bias: +2.8 mg on
ArduPlane SITL; the model linearised at gamma = 0 flown at 0.05 rad); the integral of the
*measured* error against what the station aimed at for that instant takes it out. A pure closed
loop: the shipped ArduPlane config's station (the airframe rule's gains) against a delayed,
lagged flight path whose load reading may be biased, the station's known delays the link's."""

from __future__ import annotations

import math
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from rps_gcs.config.gcs import load_gcs_config
from rps_gcs.control.spasm import Spasm, SpasmParams
from rps_gcs.prediction.linear_model import LinearModel
from rps_gcs.station import Station, Telemetry

ROOT = Path(__file__).resolve().parents[2]
G = 9.80665
UP = DOWN = 0.25


def fly(k_i: float | None, bias_g: float, duration_s: float = 60.0, gamma_ref: float = 0.05) -> list[float]:
    """gamma (true) at every tick of a hold at ``gamma_ref``; ``k_i`` None: the rule's value."""
    sets = ["reference.profile.kind=hold", "reference.preview=now"]
    if k_i is not None:
        sets.append(f"controller.spasm.k_i={k_i}")
    cfg = load_gcs_config(ROOT / "configs" / "gcs_arduplane.toml", sets)
    rate = cfg.station.control_rate_hz
    st = Station(cfg.controller, cfg.predictor, cfg.reference, rate, UP, DOWN)
    st.take_over(gamma_ref)
    V, T, dead = cfg.predictor.V_mps, cfg.predictor.T_bar_s, cfg.predictor.vehicle_delay_s
    dt = 1.0 / rate
    up_q: deque[float] = deque([1.0] * round((UP + dead) * rate))  # commands on their way and in the vehicle
    down_q: deque[Telemetry] = deque()
    gamma, n = gamma_ref, math.cos(gamma_ref)
    out = []
    for k in range(round(duration_s * rate)):
        t = k * dt
        down_q.append(Telemetry(t, t + DOWN, gamma, n + bias_g))
        while down_q and down_q[0].t_arrival_s <= t + 1e-9:
            st.ingest(down_q.popleft())
        tick = st.tick(t, gamma_ref)
        up_q.append(1.0 + tick.u_g)
        u = up_q.popleft()
        n += (u - n) * (1.0 - math.exp(-dt / T))
        gamma += G / V * (n - math.cos(gamma)) * dt
        out.append(gamma)
    return out


def steady_offset(gammas: list[float], gamma_ref: float = 0.05, last: int = 500) -> float:
    return sum(g - gamma_ref for g in gammas[-last:]) / last


def test_the_rule_gives_the_shipped_arduplane_config_an_integral():
    cfg = load_gcs_config(ROOT / "configs" / "gcs_arduplane.toml")
    c, V = cfg.controller.spasm.c, cfg.predictor.V_mps
    assert cfg.controller.spasm.k_i == pytest.approx(G * c / (4.0 * V))


@pytest.mark.parametrize("bias_g", [0.0, 0.0028, -0.01])
def test_no_steady_offset_with_the_integral(bias_g):
    without = steady_offset(fly(0.0, bias_g))
    with_i = steady_offset(fly(None, bias_g))
    assert abs(without) > 2e-4  # the paper's law: 0.25-1.0 mrad here
    assert abs(with_i) < 2e-5


def test_the_integral_judges_the_measured_error_not_the_predicted_one():
    """Integrating the predicted error zeroes the prediction, not the flight: its linearisation
    bias stays (0.4 mrad at 0.05 rad). The station's measured error is what the integral gets."""
    from rps_gcs import station as station_mod

    real = station_mod.Station._measured_error
    try:
        station_mod.Station._measured_error = lambda self: None  # the predicted error instead
        predicted_only = steady_offset(fly(None, 0.0))
    finally:
        station_mod.Station._measured_error = real
    assert abs(predicted_only) > 2e-4 > 10 * abs(steady_offset(fly(None, 0.0)))


def test_the_integral_holds_at_the_command_limit():
    """Anti-windup: while the command is cut at n_yc_max and the error asks for more, the
    integral does not grow (it would, unbounded, and overshoot after)."""
    model = LinearModel.paper(22.0, 0.12, 0.0)
    sp = Spasm(SpasmParams(c=1.2, eta=2.0, epsilon=0.08, k_i=0.5, lambda_min=0.05, lambda_max=0.2,
                           lambda_initial=0.12), model, u_min_g=-0.5, u_max_g=0.8)
    for _ in range(100):  # 0.5 rad below the reference: u far above the 0.8 g limit
        out = sp.update(theta_hat=0.0, n_y_hat=0.0, theta_c=0.5, theta_c_dot=0.0, dt_s=0.02)
        assert out.u_g > 0.8
    assert sp.integral == 0.0
    sp.update(theta_hat=0.499, n_y_hat=0.0, theta_c=0.5, theta_c_dot=0.0, dt_s=0.02)
    assert sp.integral == pytest.approx(-0.001 * 0.02)  # inside the limits: it integrates again


def test_the_aims_stay_bounded_while_no_sample_consumes_them():
    """Telemetry lost for an hour must not grow the aim log by 50 entries a second."""
    from rps_gcs.control.aims import Aims

    aims = Aims(keep_s=30.0)
    for k in range(50 * 3600):
        aims.record(k * 0.02, 0.01)
    assert len(aims) <= 30 * 50 + 2 and aims.capacity <= 4096  # compacted, not grown with the hour
    assert aims.at(1.0) is None  # an aim older than keep_s is forgotten (such a sample is stale anyway)
    assert aims.at(3599.0) == 0.01


def test_the_aims_answer_like_a_plain_list_across_compaction():
    """Against a list of every aim and a linear search, over many compactions of the arrays."""
    from rps_gcs.control.aims import Aims

    rng = np.random.default_rng(3)
    aims, every = Aims(keep_s=0.5, capacity=4), []
    t_query = 0.0
    for k in range(2000):
        acts = k * 0.02 + (0.0 if k % 7 else -0.03)  # now and then not later than the newest: not kept
        theta = float(rng.normal())
        aims.record(acts, theta)
        if not every or acts > every[-1][0]:
            every.append((acts, theta))
        t_query = max(t_query, acts - float(rng.uniform(0.0, 0.4)))
        want = [v for t, v in every if t <= t_query]
        assert aims.at(t_query) == (want[-1] if want else None)
    assert aims.capacity <= 256
