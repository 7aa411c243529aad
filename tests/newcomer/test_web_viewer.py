"""A live flight's printed viewer URL opens a working Rerun web viewer in headless Chromium
(bench/web_viewer_shot.py; skipped without the playwright package or a Chromium)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("web_viewer_shot", ROOT / "bench" / "web_viewer_shot.py")
shot = importlib.util.module_from_spec(spec)
spec.loader.exec_module(shot)


@pytest.mark.slow
def test_the_printed_url_opens_the_viewer_in_headless_chromium(tmp_path):
    pytest.importorskip("playwright.sync_api", reason="no playwright: make install installs it (the [browser] extra)")
    if shot.chromium() is None and not list(Path.home().glob(".cache/ms-playwright/chromium*")):
        pytest.skip("no Chromium on PATH: make browser installs Debian's (or set CHROMIUM=/path)")
    png = tmp_path / "viewer.png"
    url = shot.shoot(png, fly_s=6.0)
    assert "?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" in url
    assert png.stat().st_size > 20_000  # a rendered viewer, not a blank page
    from PIL import Image  # matplotlib's dependency

    colours = Image.open(png).convert("RGB").resize((200, 130)).getcolors(maxcolors=100_000)
    assert colours is not None and len(colours) > 50, "the page is (nearly) one colour"
