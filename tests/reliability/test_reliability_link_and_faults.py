"""A hostile link with a 2 s outage, a delay that changes in flight, and process kills.

Hostile: Gilbert–Elliott loss (p = 6 %, r = 14 %: ~30 % lost, mean burst 7 packets), ±200 ms
jitter, 5 % duplicates, 10 % reordering both ways, and the emulator SIGSTOPped for 2 s in
the middle of the manoeuvre. Changing delay: a test-only relay switches the one-way delay
0.15 → 0.40 → 0.15 s (total 0.3 → 0.8 → 0.3 s) while the station flies a doublet, once with
the known 0.3 s horizon and once with the measured one.
"""

from __future__ import annotations

import signal
import time

import numpy as np
import pytest

from rps_gcs.display.rerun_display import read_series
from rps_gcs.tlog import TlogWriter  # noqa: F401  (the tlog format the station writes)
from tests.support.flights import ENGAGE_LIMIT_S, RT, finish_switching, fly_hostile, fly_switching
from tests.support.procs import emu_stats, free_port, start_emu, start_gcs, stop, summary, wait_for_line

pytestmark = pytest.mark.slow

@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    out = tmp_path_factory.mktemp("hostile")
    r = fly_hostile(out)
    r["out"] = out
    return r


def test_hostile_link_loop_stays_bounded(hostile):
    s = hostile["summary"]
    assert s["internal_errors"] == 0
    assert s["status"] in ("settled", "limit_cycle"), s["status"]
    assert s["n_yc_max_abs_g"] <= 8.0 + 1e-9  # within the station's limiter (1 + n_yc_max_g)
    assert s["final_abs_error_rad"] < 0.05
    _, gamma = read_series(hostile["out"] / "run.rrd", "/fpa/delayed")
    assert np.nanmax(np.abs(gamma)) < 35.0  # degrees; the reference is 20


def test_both_failsafes_engage_and_clear_and_are_recorded(hostile):
    s = hostile["summary"]
    texts = [(e["t_s"], e["text"]) for e in s["events"]]
    station_fs = [t for t, x in texts if x.startswith("failsafe:")]
    station_back = [t for t, x in texts if x.startswith("telemetry regained")]
    assert station_fs, texts  # the vehicle's own failsafe: its one-shot STATUSTEXT may be lost (finding 8)
    assert station_back and max(station_back) > min(station_fs)
    # the vehicle's one-shot "failsafe cleared" STATUSTEXT can be lost on this link (finding 8):
    # its exit is checked on the emulator's own counters
    core = hostile["emu"]["core"]
    assert core["failsafe_entries"] >= 1 and core["failsafe_exits"] >= 1
    links = hostile["emu"]["links"]
    lost = links["downlink"]["lost"] / links["downlink"]["sent"]
    assert 0.15 < lost < 0.45  # the Gilbert–Elliott loss did bite
    assert links["downlink"]["duplicated"] > 0 and links["downlink"]["reordered"] > 0


@pytest.fixture(scope="module")
def switching(tmp_path_factory):
    base = tmp_path_factory.mktemp("switching")
    runs = {h: fly_switching(base / h, h) for h in ("known", "measured")}
    for r in runs.values():
        finish_switching(r)
    return {h: (base / h, summary(base / h)) for h in runs}


@pytest.mark.exclusive  # times a live estimate's phases to +-1 s: alone (a fresh clone's run beside the
# first files and the numba warm-up saw the return 1.4 s late)
def test_measured_horizon_follows_the_delay_change(switching):
    out, s = switching["measured"]
    t, up = read_series(out / "run.rrd", "/link/uplink_s")
    _, down = read_series(out / "run.rrd", "/link/downlink_s")
    assert len(up) > 100
    rel = t - t[0]
    # The relay's clock starts at the vehicle's first datagram, the series at the station's
    # engagement: how far apart depends on the machine's load. So the phases are found from the
    # series itself (the first downlink above 0.3 s), and the 6 s phase length is checked.
    high = np.flatnonzero(down > 0.3)
    assert len(high) > 0, "the downlink estimate never saw the 0.40 s phase"
    t_up = rel[high[0]]
    # back: the first sample after which the estimate stays below 0.3 s for a second (one low
    # sample while the machine is loaded is not the end of the phase)
    low = (rel > t_up + 1.0) & (down < 0.3)
    back = [i for i in np.flatnonzero(low) if low[(rel >= rel[i]) & (rel <= rel[i] + 1.0)].all()]
    assert back, "the downlink estimate never came back from the 0.40 s phase"
    assert rel[back[0]] - t_up == pytest.approx(6.0, abs=1.0)
    early, mid, late = rel < t_up - 0.5, (rel > t_up + 2.0) & (rel < t_up + 5.0), rel > t_up + 8.5
    assert early.sum() > 10 and mid.sum() > 10 and late.sum() > 10
    assert np.median(down[early]) == pytest.approx(0.16, abs=0.04)
    assert np.median(down[mid]) == pytest.approx(0.41, abs=0.05)
    assert np.median(down[late]) == pytest.approx(0.16, abs=0.04)
    assert np.median(up[mid]) == pytest.approx(0.40, abs=0.08)
    assert s["status"] in ("settled", "limit_cycle") and s["internal_errors"] == 0


@pytest.mark.exclusive  # shares the flights of the test above
def test_known_horizon_flies_the_changing_delay_bounded(switching):
    """The fixed 0.3 s horizon is 0.5 s short for 6 s: it must stay bounded; how much worse it
    tracks than the measured horizon is a number for docs/reliability.md, not a pass mark."""
    _, known = switching["known"]
    _, measured = switching["measured"]
    assert known["internal_errors"] == 0 and known["n_yc_max_abs_g"] < 8.0
    print("IAE known", known["iae_theta_rad_s"], "measured", measured["iae_theta_rad_s"])


def test_station_killed_and_restarted_rejoins(tmp_path):
    """SIGKILL the station mid-manoeuvre: its recording and tlog stay readable up to the kill;
    a new station on the same port takes the vehicle back (its failsafe clears)."""
    from pymavlink import mavutil

    port = free_port()
    first, second = tmp_path / "first", tmp_path / "second"
    gcs = start_gcs(first, f"udpin:127.0.0.1:{port}", 30.0, extra=RT)
    time.sleep(0.3)
    # 90 s: an upper bound, it is stopped at the end. It was 40 s, and a loaded run's second
    # station (started 1.5 s after the kill) took ~20 s to start, so the vehicle's run ended 6 s
    # into that station's flight ("telemetry silent" at 7.2 s, final error 0.088 rad)
    emu = start_emu(tmp_path / "emu.log", f"udpout:127.0.0.1:{port}", 90.0, extra=RT)
    gcs2 = None
    try:
        # fly ~3 s of the manoeuvre (a loaded machine takes seconds just to start the processes)
        assert wait_for_line(first / "gcs.out", "remote n_yc control active", ENGAGE_LIMIT_S)
        time.sleep(3.0)
        gcs.send_signal(signal.SIGKILL)
        gcs.wait(timeout=5)
        time.sleep(1.5)  # > the vehicle's 1 s failsafe timeout
        gcs2 = start_gcs(second, f"udpin:127.0.0.1:{port}", 12.0, extra=RT)
        gcs2.wait(timeout=70)  # its start-up (above) and its 12 s
    finally:
        stop(gcs, gcs2, emu)
    assert not (first / "summary.json").exists()  # killed: no summary, but the rest is readable
    _, ref = read_series(first / "run.rrd", "/fpa/ref")
    assert len(ref) > 100
    mlog = mavutil.mavlink_connection(str(first / "gcs.tlog"))
    n = sum(1 for _ in iter(lambda: mlog.recv_match(type="SET_ATTITUDE_TARGET"), None))
    assert n > 100
    s = summary(second)
    texts = [e["text"] for e in s["events"]]
    engaged = [t for t in texts if t.startswith("engaged")]
    assert engaged and "found the vehicle in FAILSAFE (in its own failsafe) at γ +" in engaged[0], texts
    # the new station takes over where the climbing vehicle is: no pushover (it was 0.30 g), and
    # its profile's step to 0.35 rad is then a step to where the vehicle already is
    t_cmd, n_yc = read_series(second / "run.rrd", "/ctrl/n_yc")
    first = n_yc[t_cmd <= t_cmd[0] + 2.0]
    assert first.size > 20 and first.min() > 0.9, first.min()
    assert s["status"] in ("settled", "limit_cycle") and s["final_abs_error_rad"] < 0.05
    core = emu_stats(tmp_path / "emu.log")["core"]
    assert core["failsafe_entries"] >= 1 and core["failsafe_exits"] >= 1
