"""The web viewer a live flight prints, opened in headless Chromium (issue 12's "done when"):
rps-emu and rps-gcs --viewer web on 127.0.0.1 (free ports), the printed URL loaded, a screenshot
taken once the flight has run a while.

    .venv/bin/python -m tools.web_viewer_shot --out docs/img/web_viewer.png

Needs the ``playwright`` package (pip) and a Chromium: Playwright's own, or the system's
(Debian: apt-get install chromium), found as /usr/bin/chromium or $CHROMIUM."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from tests.support.browser import GL_FLAGS, chromium, interrupt, start_web_flight, wait_for_url


def shoot(out_png: Path, fly_s: float = 12.0) -> str:
    """Fly, open the printed URL, screenshot into ``out_png``; returns the URL."""
    from playwright.sync_api import sync_playwright

    work = Path(tempfile.mkdtemp(prefix="rps-web-"))
    gcs, emu, gcs_log = start_web_flight(work, fly_s + 30, fly_s + 30)
    try:
        url = wait_for_url(gcs_log, 30.0)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium(), args=GL_FLAGS, headless=True)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(url, wait_until="load", timeout=60_000)
            page.wait_for_selector("canvas", timeout=60_000)
            time.sleep(fly_s)  # the flight streams in
            out_png.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out_png))
            browser.close()
        return url
    finally:
        for p in (gcs, emu):
            interrupt(p)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="out/web_viewer.png")
    ap.add_argument("--fly-s", type=float, default=12.0)
    a = ap.parse_args()
    print(shoot(Path(a.out), a.fly_s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
