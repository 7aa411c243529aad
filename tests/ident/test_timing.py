"""rps-ident's clocks (rps_gcs.ident.tlog.timing): the vehicle's clock placed on the station's from
the tlog's own TIMESYNC exchanges, a rate difference included (pure, synthetic exchanges)."""

from __future__ import annotations

import numpy as np
import pytest

from rps_gcs.ident.tlog import TlogSeries, timing

UP_S = DOWN_S = 0.25
W0 = 1000.0  # wall time of station time 0


def series(rate: float, offset_s: float = -20.0) -> TlogSeries:
    """A 60 s log: TIMESYNC at 2 Hz and load samples at 50 Hz; the vehicle clock ticks at
    ``rate`` of the station's (t_vehicle = rate * (t_station + ... ) form)."""
    to_vehicle = lambda t: rate * (t - offset_s)  # noqa: E731 - station time -> vehicle time
    s = TlogSeries()
    for ts1 in np.arange(1.0, 61.0, 0.5):
        tc1 = to_vehicle(ts1 + UP_S)
        s.requests.append((W0 + ts1, ts1))
        s.replies.append((W0 + ts1 + UP_S + DOWN_S, ts1, tc1))
    for t in np.arange(1.0, 61.0, 0.02):
        s.t_load_vehicle_s.append(to_vehicle(t))
        s.load_arrival_wall_s.append(W0 + t + DOWN_S)
    return s


@pytest.mark.parametrize("rate", [1.0, 0.992])  # 0.992: PX4 SIH on a loaded 2-core host
def test_timing_splits_the_round_trip_even_when_the_vehicle_clock_runs_slow(rate):
    s = series(rate)
    tm = timing(s)
    assert tm.uplink_s == pytest.approx(UP_S, abs=0.005) and tm.downlink_s == pytest.approx(DOWN_S, abs=0.005)
    t_station = tm.to_station_s(np.asarray(s.t_load_vehicle_s))
    true = np.arange(1.0, 61.0, 0.02)
    assert np.max(np.abs(t_station - true)) < 0.005
    if rate == 1.0:
        assert tm.drift == pytest.approx(0.0, abs=1e-9)
