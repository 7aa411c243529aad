"""A live flight's web viewer in headless Chromium: finding a Chromium, the flight (rps-gcs
--viewer web and rps-emu, each in a session of its own) and its printed URL, and a user's
Ctrl-C to end it. For the web-viewer test, tools/web_viewer_shot.py and bench/hud_lag.py."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.support.ports import HOST, free_port

BIN = Path(sys.executable).parent
URL = re.compile(r"web viewer: (http://127\.0\.0\.1:\d+/\?url=\S+)")
GL_FLAGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
            "--enable-features=Vulkan", "--no-sandbox"]


def chromium() -> str | None:
    """A Chromium to drive: $CHROMIUM, the system's, or None (then Playwright's own, if installed)."""
    for c in (os.environ.get("CHROMIUM"), shutil.which("chromium"), shutil.which("chromium-browser")):
        if c and Path(c).exists():
            return c
    return None


def start_web_flight(work: Path, gcs_s: float, emu_s: float, *gcs_args: str,
                     viewer: str = "web") -> tuple[subprocess.Popen, subprocess.Popen, Path]:
    """rps-gcs (``--viewer viewer`` on free ports, its output in WORK/gcs.log, its files in
    WORK/out) and an rps-emu flying it; returns both and the station's log. Each is a session
    leader: ``interrupt`` reaches the viewer's own children too."""
    udp, web, grpc = free_port(), free_port("tcp"), free_port("tcp")
    log = work / "gcs.log"
    with log.open("w") as out:
        gcs = subprocess.Popen([str(BIN / "rps-gcs"), "--connect", f"udpin:{HOST}:{udp}", "--out", str(work / "out"),
                                "--viewer", viewer, "--set", f"display.web_port={web}", "--set",
                                f"display.grpc_port={grpc}", *gcs_args, "--duration", str(gcs_s)],
                               stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    emu = subprocess.Popen([str(BIN / "rps-emu"), "--gcs", f"udp:{HOST}:{udp}", "--duration", str(emu_s)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    return gcs, emu, log


def interrupt(p: subprocess.Popen, timeout_s: float = 30.0) -> None:
    """A user's Ctrl-C to ``p``'s process group (started with start_new_session), SIGKILL if it hangs."""
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGINT)
        try:
            p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def wait_for_url(log: Path, timeout_s: float) -> str:
    """The web viewer's URL rps-gcs printed into ``log`` (bounded wait)."""
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        m = URL.search(log.read_text())
        if m:
            return m.group(1)
        time.sleep(0.2)
    raise RuntimeError(f"rps-gcs printed no web viewer URL:\n{log.read_text()}")
