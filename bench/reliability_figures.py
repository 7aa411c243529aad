"""Figures for docs/reliability.md: the hostile-link flight with its 2 s outage, and the
delay that changes in flight (known vs measured horizon), flown as real processes.

    .venv/bin/python bench/reliability_figures.py --out docs/img/reliability [--work out/reliability]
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
from rps_gcs.display.rerun_display import read_series


def _markers(ax, events):
    for e in events:
        x = e["t_s"]
        if e["text"].startswith("failsafe:"):
            ax.axvline(x, color="red", lw=1.2, ls="--")
        elif e["text"].startswith("telemetry regained"):
            ax.axvline(x, color="green", lw=1.2, ls="--")
        elif e["text"].startswith("vehicle: failsafe"):
            ax.axvline(x, color="purple", lw=1.2, ls=":")


def hostile_figure(run: Path, png: Path) -> dict:
    s = json.loads((run / "summary.json").read_text())
    rrd = run / "run.rrd"
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for ent, lab, kw in (("/fpa/ref", "γ_ref", dict(color="0.5")), ("/fpa/predicted", "γ predicted", {}),
                         ("/fpa/delayed", "γ telemetry", dict(ls="", marker=".", ms=2))):
        t, v = read_series(rrd, ent)
        a1.plot(t, v, label=lab, **kw)
    t, v = read_series(rrd, "/ctrl/n_yc")
    a2.plot(t, v, color="tab:red", label="n_yc [g]")
    for a in (a1, a2):
        _markers(a, s["events"])
    a1.set_ylabel("γ [deg]")
    a2.set_ylabel("n_yc [g]")
    a2.set_xlabel("station time [s]  (red: station failsafe, green: regained, purple: vehicle failsafe text)")
    a1.legend(loc="lower right")
    a1.set_title("Hostile link (GE loss ~30 %, ±200 ms, 5 % dup, 10 % reorder) + 2 s emulator SIGSTOP")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return {k: s.get(k) for k in ("status", "iae_theta_rad_s", "final_abs_error_rad", "n_yc_max_abs_g",
                                  "telemetry_samples")}


def switching_figure(runs: dict[str, Path], png: Path) -> dict:
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    out = {}
    for name, run in runs.items():
        s = json.loads((run / "summary.json").read_text())
        out[name] = {k: s.get(k) for k in ("status", "iae_theta_rad_s", "final_abs_error_rad", "n_yc_max_abs_g")}
        rrd = run / "run.rrd"
        t, v = read_series(rrd, "/fpa/delayed")
        a1.plot(t, v, ".", ms=2, label=f"γ telemetry ({name} horizon)")
        t, v = read_series(rrd, "/ctrl/n_yc")
        a2.plot(t, v, lw=1, label=f"n_yc ({name})")
        if name == "measured":
            for ent, lab in (("/link/uplink_s", "measured uplink"), ("/link/downlink_s", "measured downlink")):
                t, v = read_series(rrd, ent)
                a3.plot(t, v, label=lab)
    t, v = read_series(runs["known"] / "run.rrd", "/fpa/ref")
    a1.plot(t, v, color="0.4", label="γ_ref")
    a3.axhline(0.15, color="0.6", ls="--", label="known (configured) one-way delay")
    a1.set_ylabel("γ [deg]")
    a2.set_ylabel("n_yc [g]")
    a3.set_ylabel("delay [s]")
    a3.set_xlabel("station time [s]; the relay switches one-way delay 0.15 → 0.40 s at ≈5.3 s and back at ≈11.3 s")
    for a in (a1, a2, a3):
        a.legend(loc="upper right", fontsize=8)
    a1.set_title("Delay 0.3 → 0.8 → 0.3 s in flight: known 0.3 s horizon vs measured horizon")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/img/reliability")
    ap.add_argument("--work", default="out/reliability")
    a = ap.parse_args()
    from tests.support.flights import finish_switching, fly_hostile, fly_switching

    out, work = Path(a.out), Path(a.work)
    out.mkdir(parents=True, exist_ok=True)
    fly_hostile(work / "hostile")
    runs = {h: fly_switching(work / f"switching_{h}", h) for h in ("known", "measured")}
    for r in runs.values():
        finish_switching(r)
    res = {"hostile": hostile_figure(work / "hostile", out / "hostile_link.png"),
           "switching": switching_figure({h: work / f"switching_{h}" for h in runs}, out / "delay_switch.png")}
    print(json.dumps(res, indent=1))
    (work / "figures.json").write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
