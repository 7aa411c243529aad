"""One live station + emulator pair for SECONDS, the station's RssAnon every 2 s; prints the slope
after the first minute (docs/reliability.md, "Soak": with and without the HUD).

    .venv/bin/python bench/soak_hud_pair.py hud 240 &
    .venv/bin/python bench/soak_hud_pair.py nohud 240 display.hud_rate_hz=0

TAG names the output folder (/tmp/rps-soak-pair-TAG); the rest are rps-gcs --set overrides.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import _repo  # noqa: F401  (the repository root on sys.path: tests.support)
from tests.support.ports import free_port

BIN = Path(sys.executable).parent
SETS = ["station.telemetry_rate_hz=100", "reference.profile.kind=doublet", "reference.profile.amplitude_rad=0.2",
        "reference.profile.width_s=5.0"]


def anon_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("RssAnon:"):
            return int(line.split()[1])
    return 0


def main() -> None:
    tag, secs, extra = sys.argv[1], float(sys.argv[2]), sys.argv[3:]
    port = free_port()
    out = Path(f"/tmp/rps-soak-pair-{tag}")
    cmd = [str(BIN / "rps-gcs"), "--connect", f"udpin:127.0.0.1:{port}", "--out", str(out), "--duration", str(secs)]
    for x in SETS + extra:
        cmd += ["--set", x]
    gcs = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(1.0)
    emu = subprocess.Popen([str(BIN / "rps-emu"), "--gcs", f"udpout:127.0.0.1:{port}", "--duration", str(secs + 5)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows, t0 = [], time.monotonic()
    try:
        while gcs.poll() is None and time.monotonic() - t0 < secs + 10:
            try:
                rows.append((time.monotonic() - t0, anon_kib(gcs.pid)))
            except OSError:
                break
            time.sleep(2.0)
        gcs.wait(timeout=60)
    finally:
        emu.terminate()
        gcs.kill() if gcs.poll() is None else None
    r = np.array(rows, dtype=float)
    k = r[:, 0] > 60
    if k.sum() < 2:  # a run shorter than the warm-up: the whole run
        k = np.ones(len(r), dtype=bool)
    print(tag, json.dumps({"slope_after_60s_KiBps": round(float(np.polyfit(r[k, 0], r[k, 1], 1)[0]), 2),
                           "anon_start_KiB": r[1, 1], "anon_at_60s_KiB": float(np.interp(60, r[:, 0], r[:, 1])),
                           "anon_end_KiB": r[-1, 1]}))


if __name__ == "__main__":
    main()
