"""How far the live HUD in a real browser lags real time, read off the browser's own pixels: the
timecode every live HUD frame carries, decoded from screenshots, and the flight and browser that
take them. bench/hud_lag.py measures with it (its docstring says how); the web-viewer test
(tests/newcomer/test_web_viewer.py) flies it briefly and checks the picture is live."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from rps_gcs.display import hud_geometry as hg
from tests.support.browser import GL_FLAGS, chromium, interrupt, start_web_flight, wait_for_url


# ---- reading the timecode off a screenshot (pure) ---------------------------------------------

def _end_markers(rgb: np.ndarray) -> list[tuple[float, float, int]]:
    """Centroids (x, y) and sizes of the magenta end dots (TIMECODE_END, dimmed or not by the
    renderer's blending): blobs of pixels with red and blue high, green low."""
    from scipy import ndimage

    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    mask = (r > 110) & (b > 110) & (g < 70) & (np.abs(r - b) < 70)
    lab, n = ndimage.label(mask)
    if n == 0:
        return []
    idx = np.arange(1, n + 1)
    sizes = ndimage.sum(mask, lab, idx)
    ys, xs = zip(*ndimage.center_of_mass(mask, lab, idx))
    return [(x, y, int(s)) for x, y, s in zip(xs, ys, sizes) if s >= 6]


def strip_box(rgb: np.ndarray, margin: int = 12) -> dict | None:
    """The page region holding the timecode strip (a Playwright ``clip``), from a full shot."""
    ends = _end_markers(rgb)
    if len(ends) < 2:
        return None
    xs, ys = [e[0] for e in ends], [e[1] for e in ends]
    x0, y0 = max(0, int(min(xs)) - margin), max(0, int(min(ys)) - margin)
    return {"x": x0, "y": y0, "width": int(max(xs)) + margin - x0, "height": int(max(ys)) + margin - y0}


def read_timecode(rgb: np.ndarray) -> int | None:
    """The timecode value (ms mod 2**24) of the HUD in a screenshot (H, W, 3), or None when no
    strip is found or its check fails. The strip: the two magenta end dots furthest apart on one
    row, the data dots equally spaced between them, a dot lit when its centre is bright."""
    ends = _end_markers(rgb)
    if len(ends) < 2:
        return None
    best = None
    for i, a in enumerate(ends):
        for c in ends[i + 1:]:
            left, right = (a, c) if a[0] < c[0] else (c, a)
            dx, dy = right[0] - left[0], abs(right[1] - left[1])
            if dx > 30 and dy < 0.05 * dx and (best is None or dx > best[1][0] - best[0][0]):
                best = (left, right)
    if best is None:
        return None
    (x0, y0, _), (x1, y1, _) = best
    n = hg.TIMECODE_BITS + hg.TIMECODE_CHECK_BITS
    bits = []
    for k in range(1, n + 1):
        f = k / (n + 1)
        x, y = int(round(x0 + f * (x1 - x0))), int(round(y0 + f * (y1 - y0)))
        patch = rgb[max(y - 1, 0):y + 2, max(x - 1, 0):x + 2].astype(float)
        bits.append(int(patch.mean() > 85.0))  # ONE ~170 grey, ZERO ~30, the background ~12
    return hg.timecode_from_bits(bits)


def lag_s(value: int, wall_s: float) -> float:
    """How long before ``wall_s`` the frame with timecode ``value`` was handed over (mod the wrap,
    signed: a frame made after ``wall_s``, as one drawn while a slow screenshot ran, is negative)."""
    wrap = 1 << hg.TIMECODE_BITS
    d = (hg.timecode_value(wall_s) - value) % wrap
    return (d - wrap if d > wrap // 2 else d) / 1000.0


# ---- the flight and the browser --------------------------------------------------------------

def start_flight(work: Path, fly_s: float, display: str, sets: list[str], viewer: str = "web"
                 ) -> tuple[subprocess.Popen, subprocess.Popen, Path]:
    return start_web_flight(work, fly_s, fly_s + 10, "--display", display, *(x for s in sets for x in ("--set", s)),
                            viewer=viewer)


@contextlib.contextmanager
def _hud_page(url: str, viewport: tuple[int, int], first_timeout_s: float, want_box: bool = False):
    """Headless Chromium on ``url``, screenshots until the first timecode is read (the viewer is
    up: at most ``first_timeout_s``). Yields (page, seconds until up or None, the waiting shots'
    durations, the strip's box when ``want_box``)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium(), args=GL_FLAGS, headless=True)
        page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
        page.set_default_timeout(120_000)  # a screenshot on a loaded 2-core machine can take seconds
        t_page = time.monotonic()
        page.goto(url, wait_until="load", timeout=180_000)
        first, waits, box = None, [], None
        while first is None and time.monotonic() - t_page < first_timeout_s:
            r = _shoot(page, want_box=want_box)
            first, box, _ = r["value"], r["box"], waits.append(r["shot_s"])
            if first is None:
                time.sleep(0.5)
        try:
            yield page, (round(time.monotonic() - t_page, 1) if first is not None else None), waits, box
        finally:
            browser.close()


MIN_SHOTS_EXTRA_S = 60.0  # at most this much longer than measure_s to get min_shots


def measure_lag(url: str, measure_s: float, every_s: float, warmup_s: float, first_timeout_s: float = 240.0,
                viewport: tuple[int, int] = (1400, 900), clip_strip: bool = False, min_shots: int = 1) -> dict:
    """Screenshots until the first timecode is read (the viewer is up: at most ``first_timeout_s``),
    then ``warmup_s`` later, one every ``every_s`` for ``measure_s``, and on until ``min_shots``
    are taken (a starved browser takes 8 s a shot) for at most MIN_SHOTS_EXTRA_S more."""
    shots = []
    with _hud_page(url, viewport, first_timeout_s, want_box=clip_strip) as (page, up_s, waits, clip):
        if up_s is not None:
            time.sleep(warmup_s)
            t_end = time.monotonic() + measure_s
            t_cap = t_end + MIN_SHOTS_EXTRA_S
            while time.monotonic() < t_end or (len(shots) < min_shots and time.monotonic() < t_cap):
                t0 = time.time()
                shots.append(_shoot(page, clip))
                time.sleep(max(0.0, every_s - (time.time() - t0)))
    return {"shots": shots, "viewer_up_s": up_s, "waiting_shot_s": percentiles(waits)}


def measure_screencast(url: str, measure_s: float, warmup_s: float, first_timeout_s: float = 240.0,
                       viewport: tuple[int, int] = (1400, 900)) -> dict:
    """The browser's own frames (CDP ``Page.startScreencast``), each with the wall-clock time the
    compositor produced it (``metadata.timestamp``): the picture's age when drawn is that time
    minus the frame's timecode, with no screenshot's own rendering in between. The frames the
    browser produced and their rate are counted too."""
    import base64

    from PIL import Image

    frames: list[tuple[float, bytes]] = []
    with _hud_page(url, viewport, first_timeout_s) as (page, up_s, _, _):
        if up_s is not None:
            time.sleep(warmup_s)
            cdp = page.context.new_cdp_session(page)

            def on_frame(ev):
                frames.append((float(ev["metadata"]["timestamp"]), base64.b64decode(ev["data"])))
                cdp.send("Page.screencastFrameAck", {"sessionId": ev["sessionId"]})

            cdp.on("Page.screencastFrame", on_frame)
            cdp.send("Page.startScreencast", {"format": "png", "everyNthFrame": 1})
            page.wait_for_timeout(measure_s * 1000.0)  # frames arrive while Playwright waits
            cdp.send("Page.stopScreencast")
    shots = []
    for t_frame, png in frames:
        value = read_timecode(np.asarray(Image.open(io.BytesIO(png)).convert("RGB")))
        lag = None if value is None else lag_s(value, t_frame)
        shots.append({"t_unix": t_frame, "shot_s": 0.0, "value": value, "lag_lo_s": lag, "lag_hi_s": lag})
    span = frames[-1][0] - frames[0][0] if len(frames) > 1 else 0.0
    return {"shots": shots, "viewer_up_s": up_s, "waiting_shot_s": {},
            "frames_per_s": round((len(frames) - 1) / span, 2) if span > 0 else None}


def _shoot(page, clip: dict | None = None, want_box: bool = False) -> dict:
    """One screenshot (of the page, or only ``clip``: the strip's region) and its timecode;
    ``want_box``: also where the strip is (for a later ``clip``)."""
    from PIL import Image

    t0 = time.time()
    png = page.screenshot(clip=clip) if clip else page.screenshot()
    t1 = time.time()
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    value = read_timecode(rgb)
    return {"t_unix": t0, "shot_s": t1 - t0, "value": value, "box": strip_box(rgb) if want_box else None,
            "lag_lo_s": None if value is None else lag_s(value, t0),
            "lag_hi_s": None if value is None else lag_s(value, t1)}


def percentiles(x: list[float]) -> dict:
    if not x:
        return {}
    a = np.asarray(x)
    return {f"p{q}": round(float(np.percentile(a, q)), 3) for q in (50, 90, 99)} | {"max": round(float(a.max()), 3)}


def run(measure_s: float, every_s: float, warmup_s: float, load: bool, display: str, sets: list[str],
        viewer: str = "web", viewport: tuple[int, int] = (1400, 900), renderer: str = "auto",
        clip_strip: bool = False, screencast: bool = False, min_shots: int = 1) -> dict:
    """Fly until ``measure_s`` of screenshots are taken (after the browser is up), then Ctrl-C;
    ``viewer`` none: no browser, the station flown for ``measure_s`` (its ticks without a viewer)."""
    work = Path(tempfile.mkdtemp(prefix="rps-lag-"))
    hog = None
    if load:
        hog = subprocess.Popen([shutil.which("stress-ng") or "stress-ng", "--cpu", "2", "--timeout",
                                str(int(measure_s + 200))], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True)
    gcs, emu, log = start_flight(work, measure_s + 180.0 + (MIN_SHOTS_EXTRA_S if min_shots > 1 else 0.0), display,
                                 sets, viewer)
    t_start = time.monotonic()
    try:
        if viewer == "none":
            time.sleep(measure_s)
            m = {"shots": [], "viewer_up_s": None, "waiting_shot_s": {}}
        else:
            url = wait_for_url(log, 60.0)
            if renderer != "auto":  # the Rerun web viewer's own switch (rerun-io/rerun#4981)
                url += f"&renderer={renderer}"
            m = (measure_screencast(url, measure_s, warmup_s, viewport=viewport) if screencast else
                 measure_lag(url, measure_s, every_s, warmup_s, viewport=viewport, clip_strip=clip_strip,
                             min_shots=min_shots))
    finally:
        flown_s = time.monotonic() - t_start
        for p in (gcs, emu):
            interrupt(p)
        if hog is not None:
            os.killpg(hog.pid, signal.SIGTERM)
            hog.wait(timeout=10)
    out = summarise(m, work, flown_s, load, display, sets)
    out["viewport"] = f"{viewport[0]}x{viewport[1]}"
    out["renderer"] = renderer
    out["clip_strip"] = clip_strip
    out["method"] = "screencast" if screencast else "screenshots"
    out["frames_per_s"] = m.get("frames_per_s")
    return out


def summarise(m: dict, work: Path, fly_s: float, load: bool, display: str, sets: list[str]) -> dict:
    shots = m["shots"]
    hi = [s["lag_hi_s"] for s in shots if s["lag_hi_s"] is not None]
    lo = [s["lag_lo_s"] for s in shots if s["lag_lo_s"] is not None]
    out = {"load": "stress-ng --cpu 2" if load else "no hogs of ours", "display": display, "sets": sets,
           "flown_s": round(fly_s, 1),
           "viewer_up_s": m["viewer_up_s"], "shots": len(shots), "decoded": len(hi),
           "lag_s": percentiles(hi), "lag_lo_s": percentiles(lo),
           "screenshot_s": percentiles([s["shot_s"] for s in shots]), "waiting_shot_s": m["waiting_shot_s"],
           "loadavg": [round(x, 2) for x in os.getloadavg()]}
    summary = work / "out" / "summary.json"
    if summary.exists():
        s = json.loads(summary.read_text())
        rate, engaged = s["control_rate_hz"], s.get("engaged_at_s")
        out["ticks"] = s["ticks"]
        out["ticks_due"] = int((fly_s - engaged) * rate) if engaged is not None else None
        out["output_errors"] = s["output_errors"]
        out["overruns"] = s["control_tick_overruns"]
    rrd = work / "out" / "run.rrd"
    if rrd.exists():
        out["rrd_mb"] = round(rrd.stat().st_size / 1e6, 2)
        out["rrd_mb_per_h"] = round(rrd.stat().st_size / 1e6 * 3600.0 / fly_s, 1)
    errors = [line for line in (work / "gcs.log").read_text().splitlines() if "ERROR" in line]
    out["gcs_error_lines"] = errors[:5]
    out["work"] = str(work)
    (work / "shots.json").write_text(json.dumps(shots))  # every shot, for a closer look
    return out
