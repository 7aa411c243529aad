"""How far the live HUD in a real browser lags real time, read off the browser's own pixels.

    .venv/bin/python bench/hud_lag.py [--measure-s 30] [--load] [--display pilot] [--set display.hud_rate_hz=10]

rps-emu and rps-gcs --viewer web on 127.0.0.1 (free ports), the printed URL in headless Chromium
(tests/support/browser.py's launch), then a screenshot every ``--every-s``: each HUD frame carries
its wall-clock time as a strip of dots (rps_gcs.display.hud_geometry: the timecode), decoded
here from the screenshot and compared with the wall clock. A screenshot's frame was drawn
between the call and its return, so each shot gives a lag interval: ``lag_lo`` (the call's
start) and ``lag_hi`` (its end, reported as *the* lag: the honest upper bound). ``--load`` runs
``stress-ng --cpu 2`` beside it. Also reported: the station's control ticks made vs due (its
summary.json), its output errors, run.rrd's size, the load average.

A decoding that fails (no timecode in view: the viewer not up yet, or a frame the check
rejects) is counted, not guessed.
"""

from __future__ import annotations

import argparse
import json
import sys

import _repo  # noqa: F401  (the repository root on sys.path: tests.support)
from tests.support.hud_lag import run


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--measure-s", type=float, default=30.0, help="screenshots for this long, then Ctrl-C")
    ap.add_argument("--every-s", type=float, default=0.5, help="a screenshot this often")
    ap.add_argument("--warmup-s", type=float, default=4.0, help="after the canvas appears, before measuring")
    ap.add_argument("--load", action="store_true", help="stress-ng --cpu 2 beside the flight")
    ap.add_argument("--display", default="pilot", choices=["pilot", "hud", "engineer", "both"])
    ap.add_argument("--set", action="append", default=[], help="rps-gcs --set, repeatable")
    ap.add_argument("--viewport", default="1400x900", help="the browser's page, WxH")
    ap.add_argument("--viewer", default="web", choices=["web", "none"], help="none: no viewer, no browser (ticks)")
    ap.add_argument("--renderer", default="auto", choices=["auto", "webgl", "webgpu"],
                    help="the web viewer's graphics backend (its URL's renderer=)")
    ap.add_argument("--clip-strip", action="store_true",
                    help="after the first shot, capture only the timecode strip's region (a faster shot)")
    ap.add_argument("--screencast", action="store_true",
                    help="read the browser's own frames and their times (CDP screencast) instead of screenshots")
    a = ap.parse_args()
    out = run(a.measure_s, a.every_s, a.warmup_s, a.load, a.display, a.set, a.viewer,
              tuple(int(x) for x in a.viewport.split("x")), a.renderer, a.clip_strip, a.screencast)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
