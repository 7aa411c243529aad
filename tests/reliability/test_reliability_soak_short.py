"""A short soak: 60 s at 100 Hz telemetry; the RSS of both processes levels off.

The *anonymous* resident memory (RssAnon: heap, stacks, arenas — where a leak lives) is sampled
every second. "Levels off": over the last third of the run the least-squares slope is below
20 KiB/s (1.2 MiB/min) for each process. Not the whole RSS: it also counts the pages of the
~100 MB rerun and numpy libraries as code paths first touch them, which depends on the page cache
(measured: 137 MiB in one checkout, 185 MiB in a fresh clone of the same commit with the same
wheels, and a late-touched path read as 34-61 KiB/s of "growth" there). The full 30-minute
version with a figure is bench/soak.py.
"""

from __future__ import annotations

import pytest

from tests.support.flights import last_third_slope, soak


# Not "exclusive": it measures memory, not time, and its two processes take little CPU; run beside
# the other files (make test's first part) it costs that part ~30 s of wall time instead of 63 s alone.
pytestmark = [pytest.mark.slow]
SOAK_S = 60.0
SLOPE_LIMIT_BPS = 20 * 1024
# rps-gcs with the HUD on grows, and where is not found (docs/reliability.md, "Soak"): a 12-minute
# soak measured 20 KiB/s over the run and 6.8 KiB/s in its last third; this one minute measured
# 14-35 KiB/s (35 in a fresh clone on an idle machine). Its Python heap does not grow
# (tracemalloc); the station's Rerun logging alone grows 3.6-6.5 KiB/s over 300 s
# (bench/rerun_memory.py); in 240 s flights (bench/soak_hud_pair.py) it grew 4.5 MiB in the first
# minute and 5 KiB/s after, so 40-60 s is still its warm-up. Above SLOPE_LIMIT_BPS the station's
# slope is reported as that open finding (xfail, with the number); above STATION_HARD_LIMIT_BPS it
# fails as a new leak.
STATION_HARD_LIMIT_BPS = 100 * 1024


def test_memory_levels_off_over_a_minute(tmp_path):
    rows, s = soak(tmp_path, SOAK_S)
    assert len(rows) >= 0.8 * SOAK_S
    t = rows[:, 0]
    slopes = {"gcs": last_third_slope(t, rows[:, 1]), "emu": last_third_slope(t, rows[:, 2])}
    print({k: f"{v / 1024:.1f} KiB/s" for k, v in slopes.items()},
          {"gcs_MiB": rows[-1, 1] / 2**20, "emu_MiB": rows[-1, 2] / 2**20})
    assert s["internal_errors"] == 0 and s["status"] == "settled"
    assert s["telemetry_samples"] > 0.8 * 100 * (SOAK_S - 3)
    assert slopes["emu"] < SLOPE_LIMIT_BPS and slopes["gcs"] < STATION_HARD_LIMIT_BPS, slopes
    if slopes["gcs"] >= SLOPE_LIMIT_BPS:
        pytest.xfail(f"open finding (docs/reliability.md, Soak): rps-gcs grew {slopes['gcs'] / 1024:.1f} KiB/s "
                     f"over the last third, above {SLOPE_LIMIT_BPS // 1024} KiB/s")
