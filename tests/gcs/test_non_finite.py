"""Issue 11, item 1: one NaN or inf must not break the station for the rest of the flight.

The endpoint drops non-finite telemetry and counts it; the Station never keeps a non-finite
sample, never lets one into lambda_hat, the prefilter or the command history; the adapters
and the endpoint never put one on the wire."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.adapters import VehicleView
from rps_gcs.adapters.px4 import Px4Adapter
from rps_gcs.adapters.rps import RpsAdapter
from rps_gcs.config.gcs import load_gcs_config
from rps_gcs.mavlink.endpoint import GcsEndpoint, Kinematics, Load, Position
from rps_gcs.mavlink.vehicle import VehicleState, observe_all
from rps_gcs.station import LinkEstimate, Station, Telemetry

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
NAN, INF = float("nan"), float("inf")


def station(*sets: str) -> Station:
    f = load_gcs_config(CONFIGS / "gcs.toml", list(sets))
    return Station(f.controller, f.predictor, f.reference, f.station.control_rate_hz,
                   f.link.uplink_delay_s, f.link.downlink_delay_s)


def fly(st: Station, n: int, t0_s: float = 0.0, **tick_kw) -> list:
    ticks = []
    for k in range(n):
        t = t0_s + k * st.dt_s
        st.ingest(Telemetry(t - 0.25, t, 0.01, 1.0))
        ticks.append(st.tick(t, **tick_kw))
    return ticks


def all_finite(tick) -> bool:
    return all(math.isfinite(v) for v in (tick.u_g, tick.theta_pred_rad, tick.n_y_pred_g, tick.theta_ref_rad,
                                          tick.theta_c_rad, tick.theta_c_dot_radps))


@pytest.mark.parametrize("bad", [dict(theta_rad=NAN), dict(n_y_g=INF), dict(t_meas_s=NAN), dict(n_y_g=-INF)])
def test_one_non_finite_sample_is_refused_and_the_flight_goes_on(bad):
    st = station()
    fly(st, 50)
    t = 50 * st.dt_s
    sample = dict(t_meas_s=t, t_arrival_s=t, theta_rad=0.02, n_y_g=1.0) | bad
    assert st.ingest(Telemetry(**sample)) is False
    ticks = fly(st, 700, t0_s=t)
    assert all(all_finite(tk) for tk in ticks)
    assert math.isfinite(st.spasm.lambda_hat)
    assert all(math.isfinite(u) for _, u in st.history.segments(0.0, ticks[-1].t_s))


@pytest.mark.parametrize("controller", ["spasm", "lqr", "direct"])
def test_a_non_finite_pilot_command_keeps_the_last_finite_one(controller):
    st = station(f"controller.kind={controller}")
    fly(st, 20, raw_rad=0.1)
    tick = st.tick(20 * st.dt_s, raw_rad=NAN)
    assert tick.raw_command_rad == 0.1 and tick.non_finite and all_finite(tick)
    after = fly(st, 100, t0_s=21 * st.dt_s, raw_rad=0.1)
    assert all(all_finite(tk) for tk in after) and math.isfinite(st.prefilter.x_c)
    assert st.non_finite_ticks == 1


def test_a_non_finite_measured_link_falls_back_to_the_configured_delays():
    st = station("predictor.horizon=measured")
    fly(st, 20)
    tick = st.tick(0.5, measured=LinkEstimate(True, NAN, NAN, NAN))
    assert all_finite(tick) and math.isfinite(st.spasm.lambda_hat)


def test_spasm_estimate_is_never_non_finite():
    st = station()
    fly(st, 10)
    lam = st.spasm.lambda_hat
    st.spasm.update(0.1, INF, 0.0, 0.0, st.dt_s)  # s and xi infinite: the step is refused
    assert st.spasm.lambda_hat == lam


class _Cap:
    def __init__(self):
        self.buf = b""

    def write(self, b):
        self.buf += bytes(b)


def _vehicle():
    cap = _Cap()
    return mavlink.MAVLink(cap, srcSystem=1, srcComponent=1), cap


def _frame(mav, cap, msg) -> bytes:
    cap.buf = b""
    mav.send(msg)
    return cap.buf


def test_endpoint_drops_non_finite_telemetry_and_counts_it():
    ep = GcsEndpoint(target_system=1)
    v, c = _vehicle()
    # the position still draws the track; no sample comes of a non-finite velocity
    assert ep.receive(0.0, _frame(v, c, v.local_position_ned_encode(1000, 0, 0, 0, 240.0, 0, NAN))) == [
        Position((0.0, 0.0, 0.0))]
    assert ep.receive(0.0, _frame(v, c, v.local_position_ned_encode(1000, 0, 0, 0, INF, 0, 0))) == [
        Position((0.0, 0.0, 0.0))]
    assert ep.receive(0.0, _frame(v, c, v.highres_imu_encode(10, 0, 0, INF, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))) == []
    events = [e for msg in (v.attitude_encode(10, 0.1, 0.2, 0, 0, 0, 0), v.attitude_encode(20, NAN, NAN, 0, 0, 0, 0),
                            v.vfr_hud_encode(NAN, 0, 0, 0, 0, 0)) for e in ep.receive(0.0, _frame(v, c, msg))]
    state = observe_all(VehicleState(), events)
    assert (state.roll_rad, state.pitch_rad) == pytest.approx((0.1, 0.2))  # the last good attitude stays
    assert ep.counters.rx_non_finite == 5
    good = ep.receive(0.1, _frame(v, c, v.local_position_ned_encode(1100, 0, 0, 0, 240.0, 0, -24.0)))
    assert isinstance(good[-1], Kinematics)
    good = ep.receive(0.1, _frame(v, c, v.highres_imu_encode(1_100_000, 0, 0, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)))
    assert isinstance(good[0], Load)


def test_endpoint_never_puts_a_non_finite_value_on_the_wire():
    ep = GcsEndpoint(target_system=1)
    ep.send(0.0, ep.tx.set_attitude_target_encode(0, 1, 1, 0, [1.0, 0.0, 0.0, 0.0], 0.0, NAN, 0.0, 0.0))
    ep.send(0.0, ep.tx.set_attitude_target_encode(0, 1, 1, 0, [NAN, 0.0, 0.0, 0.0], 0.0, 0.1, 0.0, 0.0))
    ep.send(0.0, ep.tx.named_value_float_encode(0, b"NYC", INF))
    assert ep.take_frames() == [] and ep.counters.tx_non_finite == 3


@pytest.mark.parametrize("adapter", [Px4Adapter(), RpsAdapter()])
@pytest.mark.parametrize("view, n_yc", [
    (VehicleView(1, 1, 30.0, 0.1, 0.1, roll_rad=NAN), 1.2),
    (VehicleView(1, 1, NAN, 0.1, 0.1, roll_rad=0.0), 1.2),
    (VehicleView(1, 1, 30.0, NAN, 0.1, roll_rad=0.0), 1.2),
    (VehicleView(1, 1, 30.0, 0.1, 0.1, roll_rad=0.0), NAN),
])
def test_adapters_never_build_a_non_finite_setpoint(adapter, view, n_yc):
    from rps_gcs.mavlink.finite import has_non_finite_field

    for m in adapter.command_frames(1.0, n_yc, view):
        assert not has_non_finite_field(m)
