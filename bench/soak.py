"""The full soak: both processes for 30 min at 100 Hz telemetry, RSS every second, a curve.

    .venv/bin/python bench/soak.py --minutes 30 --out docs/img/reliability/soak.png [--work out/soak]

Prints the last-third slope of each RSS curve (KiB/s); tests/reliability/test_reliability_soak_short.py
is the 60 s version in make test.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import _repo  # noqa: F401  (the repository root on sys.path: tests.support)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--out", default="docs/img/reliability/soak.png")
    ap.add_argument("--work", default="out/soak")
    a = ap.parse_args()
    from tests.support.flights import last_third_slope, soak

    rows, s = soak(Path(a.work), a.minutes * 60.0)
    t = rows[:, 0]
    res = {"ran_s": float(t[-1]), "status": s.get("status"), "telemetry_samples": s.get("telemetry_samples"),
           "gcs_MiB_end": rows[-1, 1] / 2**20, "emu_MiB_end": rows[-1, 2] / 2**20,
           "gcs_slope_KiBps": last_third_slope(t, rows[:, 1]) / 1024,
           "emu_slope_KiBps": last_third_slope(t, rows[:, 2]) / 1024}
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t / 60, rows[:, 1] / 2**20, label="rps-gcs RSS")
    ax.plot(t / 60, rows[:, 2] / 2**20, label="rps-emu RSS")
    ax.set_xlabel("minutes")
    ax.set_ylabel("MiB")
    ax.legend()
    ax.set_title(f"Soak, 100 Hz telemetry: last-third slope gcs {res['gcs_slope_KiBps']:.1f}, "
                 f"emu {res['emu_slope_KiBps']:.1f} KiB/s")
    fig.tight_layout()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    (Path(a.work) / "soak.json").write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
