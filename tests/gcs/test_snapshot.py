"""The station's snapshot: one frozen value the live readers (status line, HUD, summary) read,
what engagement waits for said from it in order, and the status line made from it."""

import dataclasses
import math

import pytest

from rps_gcs.mavlink.timesync import SyncSample
from rps_gcs.mavlink.vehicle import VehicleState
from rps_gcs.session.snapshot import StationSnapshot
from rps_gcs.station import LinkEstimate, StationTick, Telemetry

VALID = LinkEstimate(True, 0.25, 0.25, 0.5)


def ready(**kw) -> StationSnapshot:
    """A snapshot of a station that may engage now (a fresh synced sample, a measured link)."""
    base = StationSnapshot(
        t_s=10.0, target_system=1, vehicle=VehicleState(autopilot=3, custom_mode=15),
        latest=Telemetry(9.7, 9.95, 0.05, 1.0), latest_synced=True, speed_mps=25.0, phase="WAITING",
        engaged=False, tick=None, n_yc_g=None, link=VALID, loss=0.0, last_arrival_s=9.95, flowing=True,
        clock=SyncSample(9.0, 0.5, 0.0), suspect="", failsafe=False, limits_known=True, alerts=(), age_bound_s=0.75)
    return dataclasses.replace(base, **kw)


def test_the_snapshot_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        ready().t_s = 11.0


@pytest.mark.parametrize("change, words", [
    ({"target_system": None}, "a vehicle's telemetry"),
    ({"latest": None}, "a vehicle's telemetry"),
    ({"flowing": False}, "telemetry at the requested rate"),
    ({"clock": None}, "a TIMESYNC clock offset"),
    ({"latest_synced": False}, "a TIMESYNC clock offset"),
    ({"link": LinkEstimate(False, 0.25, 0.25, math.nan)}, "a TIMESYNC clock offset"),
    ({"suspect": "uplink over its bound"}, "a consistent link (uplink over its bound)"),
    ({"latest": Telemetry(8.0, 9.95, 0.05, 1.0)}, "fresh telemetry (the newest sample is 2.00 s old)"),
    ({"limits_known": False}, "the autopilot's limits"),
    ({}, ""),
    ({"engaged": True, "flowing": False}, ""),  # engaged: nothing to wait for
])
def test_what_engagement_waits_for_in_order(change, words):
    got = ready(**change).waiting_for
    assert got.startswith(words) if words else got == ""


def test_the_status_line_reads_the_last_tick_and_the_vehicle():
    tick = StationTick(9.98, 0.1, 0.1, 0.0, 0.1, 0.05, 0.0, 0.3, 0.08, 0.01, 0.55, 0.02, 1.2, 0.3, 0.3)
    st = ready(tick=tick, n_yc_g=1.3, engaged=True, phase="IN_MODE", alerts=("link suspect",)).status()
    assert st.heard and st.phase == "IN_MODE" and st.mode == "GUIDED"
    assert (st.gamma_ref_rad, st.n_yc_g, st.lambda_hat) == (0.1, 1.3, 1.2)
    assert st.rtt_s == 0.5 and st.gamma_rad == 0.05 and st.sample_age_s == pytest.approx(0.3)
    assert st.alerts == ("link suspect",) and st.waiting_for == "" and not st.failsafe


def test_the_status_line_before_any_vehicle():
    st = ready(target_system=None, latest=None, link=LinkEstimate(False, 0.25, 0.25, math.nan), failsafe=True).status()
    assert not st.heard and st.waiting_for == "a vehicle's telemetry" and not st.failsafe  # no sample: no failsafe
    assert all(math.isnan(v) for v in (st.rtt_s, st.loss, st.gamma_rad, st.gamma_ref_rad, st.n_yc_g, st.lambda_hat,
                                       st.sample_age_s))


def test_a_loss_not_judged_yet_is_printed_as_unknown_not_as_a_figure():
    from rps_gcs.shell.console import status_line

    assert math.isnan(ready(loss=None).status().loss)
    assert "loss - |" in status_line(ready(loss=None).status())
    assert "loss 3% |" in status_line(ready(loss=0.03).status())
