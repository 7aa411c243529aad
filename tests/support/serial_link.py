"""A serial cable on this machine: two pseudo-terminals joined by socat (Debian: apt-get install
socat), and the radio-like link flown over it (docs/serial.md).

A pty moves bytes as fast as they are written, whatever the baud, so the radio is the emulator's
own link models: the netem core's ``rate`` (a SiK-class radio on a 57 600 baud port carries at most
the port's 5 760 B/s; 46 kbit/s = 5 750 B/s each way), the Case II delay the station's config
knows, and ``limit`` frames of buffer (what a full one costs is docs/serial.md's measurement).
"""

from __future__ import annotations

import shutil
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tests.support.procs import start_emu, start_gcs

BAUD = 57_600
RADIO_RATE = "rate 46kbit"
RADIO_BUFFER_FRAMES = 64
RADIO = f"delay 250ms {RADIO_RATE} limit {RADIO_BUFFER_FRAMES}"  # one direction, the Case II delay


def socat() -> str | None:
    return shutil.which("socat")


@contextmanager
def pty_pair(where: Path, timeout_s: float = 10.0) -> Iterator[tuple[str, str]]:
    """Two connection strings (``serial:WHERE/vehicle:57600``, ``serial:WHERE/station:57600``) of
    the two ends of one socat pty pair, for as long as the block runs; socat is stopped after."""
    where.mkdir(parents=True, exist_ok=True)
    ends = (where / "vehicle", where / "station")
    with (where / "socat.log").open("w") as log:
        p = subprocess.Popen([socat(), "-d", "-d", *(f"pty,raw,echo=0,link={e}" for e in ends)],
                             stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + timeout_s
        for _ in range(int(timeout_s / 0.05) + 1):
            if all(e.exists() for e in ends) or p.poll() is not None or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        if not all(e.exists() for e in ends):
            raise RuntimeError(f"socat made no pty pair: {(where / 'socat.log').read_text()}")
        yield tuple(f"serial:{e}:{BAUD}" for e in ends)  # type: ignore[misc]
    finally:
        p.terminate()
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def fly_over_radio(out: Path, vehicle: str, station: str, duration_s: float, radio: str = RADIO,
                   sets: tuple[str, ...] = ()) -> subprocess.Popen:
    """A station on ``station`` and an emulator on ``vehicle`` (pty_pair's ends), the radio link
    in the emulator both ways; returns the station (its ``emu`` attribute: the emulator)."""
    gcs = start_gcs(out, station, duration_s, *sets)
    gcs.emu = start_emu(out / "emu.log", vehicle, duration_s + 60, radio, radio)
    return gcs
