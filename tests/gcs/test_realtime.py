"""rps_gcs.realtime without privileges: the lateness shape the three processes share, the
argument, and a request of nothing (the processes then change nothing but still report)."""

from __future__ import annotations

import argparse
import os

import pytest

from rps_gcs.metrics import lateness_ms
from rps_gcs.realtime import DEFAULT_PRIORITY, add_realtime_arguments, enter_realtime, realtime_request


def test_lateness_is_reported_in_ms_with_every_percentile_and_early_shows_as_a_negative_min():
    d = lateness_ms([0.001] * 98 + [0.004, -0.0005])
    assert set(d) == {"n", "min", "p50", "p99", "p999", "max"}
    assert d["n"] == 100 and d["min"] == -0.5 and d["p50"] == 1.0 and d["max"] == 4.0


def test_lateness_of_no_samples_has_the_same_keys():
    assert lateness_ms([]) == {"n": 0, "min": None, "p50": None, "p99": None, "p999": None, "max": None}


def test_whole_run_count_and_extremes_override_the_window():
    d = lateness_ms([0.001, 0.002], count=10, min_s=0.0, max_s=0.05)
    assert (d["n"], d["min"], d["max"]) == (10, 0.0, 50.0)


def test_the_flag_takes_an_optional_priority_and_a_policy():
    ap = argparse.ArgumentParser()
    add_realtime_arguments(ap)
    assert realtime_request(ap.parse_args([])) is None
    assert realtime_request(ap.parse_args(["--realtime"])).priority == DEFAULT_PRIORITY
    r = realtime_request(ap.parse_args(["--realtime", "42", "--realtime-policy", "rr"]))
    assert (r.priority, r.policy) == (42, "rr")
    with pytest.raises(SystemExit):
        ap.parse_args(["--realtime", "0"])


def test_no_request_changes_nothing_and_reads_the_scheduler_back():
    before = os.sched_getscheduler(0)
    mode = enter_realtime(None, warn=pytest.fail)
    d = mode.as_dict()
    assert os.sched_getscheduler(0) == before
    assert d["requested"] is None and d["gc_frozen_objects"] == 0 and not d["memory_locked"]
    assert mode.line().startswith("real-time mode: off")


def test_a_loop_that_is_only_busy_still_blocks_now_and_then():
    """A loop never idle (each callback schedules the next, as ticks that are already due or a
    flood to read do) polls with a zero timeout and would never block; the selector sleeps a
    turn once per ``block_every_s`` in which the thread did not block, so RLIMIT_RTTIME's count
    is reset and the watchdog fires only for code that does not return to the loop."""
    import asyncio
    import time

    from rps_gcs.realtime import BlockingSelector, _voluntary_switches

    sel = BlockingSelector(block_every_s=0.02)
    loop = asyncio.SelectorEventLoop(sel)
    t_end = time.monotonic() + 0.3

    def busy():
        t = time.monotonic()
        while time.monotonic() - t < 0.001:  # 1 ms of work, then straight back to the loop
            pass
        if time.monotonic() < t_end:
            loop.call_soon(busy)
        else:
            loop.stop()

    before = _voluntary_switches()
    loop.call_soon(busy)
    try:
        loop.run_forever()
    finally:
        loop.close()
    # 0.3 s with a block at least every 20 ms: ~15 voluntary switches, forced or the thread's own
    # (handing the GIL to another thread blocks too: pytest-xdist's I/O thread on a busy host);
    # at least one forced, since the loop itself never blocks
    blocked = _voluntary_switches() - before
    assert sel.forced_blocks >= 1 and blocked >= sel.forced_blocks
    assert blocked >= 5, (blocked, sel.forced_blocks)


def test_a_loop_that_blocks_by_itself_is_left_alone():
    import asyncio

    from rps_gcs.realtime import BlockingSelector

    sel = BlockingSelector(block_every_s=0.02)
    loop = asyncio.SelectorEventLoop(sel)
    try:
        loop.run_until_complete(asyncio.sleep(0.2))  # idle: select() blocks for the timer
    finally:
        loop.close()
    assert sel.forced_blocks == 0
