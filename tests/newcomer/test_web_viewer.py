"""A live flight's printed viewer URL opens a working Rerun web viewer in headless Chromium, and
the HUD it shows is a live picture: every live frame carries its wall-clock time as a strip of
dots (the timecode), read here off the browser's own screenshots (bench/hud_lag.py). Checked:
the timecode is read in every shot, the picture moves on between the first and the last shot
(the issue's browser never got past t = 0.8 s), and the flight logs no ERROR. How *old* the
picture is, is a measurement, not an assertion: it depends on how much CPU the software-rendering
browser gets (1.5-10.5 s seen for the HUD alone on this machine, 33 s beside two hogs), so bench/hud_lag.py
measures it and docs/performance.md has the figures. Skipped without playwright or a Chromium."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.support import hud_lag as lag
from tests.support.browser import chromium

# a screenshot slower than this: Chromium itself is starved (16-120 s a shot were measured at load
# averages of 8-16 on 2 cores, docs/performance.md), and what it shows says nothing of rps
SLOW_BROWSER_S = 5.0


def _needs_a_browser():
    pytest.importorskip("playwright.sync_api", reason="no playwright: make install installs it (the [browser] extra)")
    if chromium() is None and not list(Path.home().glob(".cache/ms-playwright/chromium*")):
        pytest.skip("no Chromium on PATH: make browser installs Debian's (or set CHROMIUM=/path)")


def test_the_timecode_reads_back_from_a_drawn_strip():
    """The decoder on a strip drawn as the HUD draws it (dots on the dark background, blurred a
    little as a renderer does), and its check rejecting a misread dot."""
    from scipy import ndimage

    from rps_gcs.display import hud_geometry as hg

    wall_s = 1_766_412_345.678
    img = np.full((120, 900, 3), (8, 12, 16), dtype=np.uint8)
    xy = hg.timecode_positions()
    px = (xy[:, 0] - xy[0, 0]) / (xy[-1, 0] - xy[0, 0]) * 800 + 50
    yy, xx = np.mgrid[0:120, 0:900]
    for x, colour in zip(px, hg.timecode_colors(wall_s)):
        img[(xx - x) ** 2 + (yy - 60) ** 2 <= 7 ** 2] = colour
    img = ndimage.uniform_filter(img, size=(3, 3, 1))
    assert lag.read_timecode(img) == hg.timecode_value(wall_s)
    assert lag.lag_s(hg.timecode_value(wall_s), wall_s + 0.25) == pytest.approx(0.25, abs=0.002)
    bits = hg.timecode_bits(hg.timecode_value(wall_s))
    bits[5] ^= 1
    assert hg.timecode_from_bits(bits) is None
    assert lag.read_timecode(np.zeros((50, 50, 3), dtype=np.uint8)) is None  # no strip: no value


@pytest.mark.slow
@pytest.mark.timeout(600)  # the viewer's wasm can take minutes to come up on a loaded machine
def test_the_printed_url_shows_a_live_hud_in_headless_chromium():
    _needs_a_browser()
    # the HUD alone (--display hud): with the 3D view beside it a software-rendered browser's
    # picture was 3.7-8.8 s old on an idle machine, the HUD alone 1.5 s (docs/performance.md)
    # at least 3 shots: beside stress-ng --cpu 2 one shot took 8 s and a 6 s window held only one
    out = lag.run(measure_s=6.0, every_s=1.0, warmup_s=2.0, load=False, display="hud", sets=[], min_shots=3)
    assert not out["gcs_error_lines"], out  # a normal web flight logs no ERROR (the flush timeout was one)
    if out["viewer_up_s"] is None and out["waiting_shot_s"].get("p50", 0.0) > SLOW_BROWSER_S:
        pytest.skip(f"the browser never showed the HUD in 240 s, {out['waiting_shot_s']['p50']:.0f} s a frame "
                    f"(load average {out['loadavg'][0]}): too starved to judge")
    assert out["viewer_up_s"] is not None, f"no HUD timecode was ever read off the page: {out}"
    assert out["decoded"] >= 1 and out["decoded"] == out["shots"], out  # every shot taken is read
    values = [sh["value"] for sh in json.loads((Path(out["work"]) / "shots.json").read_text())]
    wrap = 1 << lag.hg.TIMECODE_BITS
    moved_ms = (values[-1] - values[0]) % wrap
    print(f"picture age (screenshots, an upper bound of ~a shot's time): {out['lag_s']}; "
          f"a shot took {out['screenshot_s']}; load average {out['loadavg']}")
    if len(values) >= 2 and moved_ms == 0 and out["screenshot_s"]["p50"] > SLOW_BROWSER_S:
        pytest.skip(f"the browser itself renders a frame in {out['screenshot_s']['p50']:.0f} s (load average "
                    f"{out['loadavg'][0]}): too starved to show a new picture in {len(values)} shots")
    assert len(values) >= 2 and 0 < moved_ms < wrap // 2, (values, out)  # a live picture, not a frozen one
