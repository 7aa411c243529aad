"""ArduPlane SITL flights behind docs/real-autopilot.md: rps-gcs (SPASM, identified profile) and the
plain PI baseline, side by side, through 250 ms and 500 ms each way.

    ARDUPLANE_BIN=... ARDUPLANE_DEFAULTS=... python bench/sitl_flights.py --out out/bench-sitl [--jobs 2]

Each flight is tests/sitl/harness.py (a private network namespace, an observer on SITL's own
port). Writes OUT/table.json and OUT/table.md (the metrics of every flight) and one figure per
manoeuvre and delay into docs/img/real_autopilot/ (gamma and its reference, airspeed, n_z).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HARNESS = ROOT / "tests" / "sitl" / "harness.py"
# (label, station, extra --set for rps-gcs): the shipped config (reference-load surface), the
# paper's surface, and the plain PI; each flies every manoeuvre
VARIANTS = {"rps": ("rps", []), "rps-paper": ("rps", ["controller.spasm.surface=paper"]), "pi": ("pi", [])}
MANOEUVRES = [("step", 250), ("doublet", 250), ("step", 500), ("step", 1000)]
FLIGHTS = [(label, sc, ms) for sc, ms in MANOEUVRES for label in VARIANTS]
LABELS = {"rps": "rps-gcs SPASM, reference-load surface (shipped)", "rps-paper": "rps-gcs SPASM, the paper's surface",
          "pi": "plain PI (Kp = Ki = 0.3), no prediction"}
KEYS = ("mean_abs_error_last_10s_rad", "iae_30s_after_manoeuvre_start_rad_s", "nz_peak_to_peak_last_10s_g",
        "airspeed_min_mps", "airspeed_max_mps", "altitude_min_m", "guided_kept", "mode_after_exit")


def run(out: Path, label: str, scenario: str, ms: int) -> dict:
    station, sets = VARIANTS[label]
    d = out / f"{label}_{scenario}_{ms}"
    cmd = [sys.executable, str(HARNESS), "--station", station, "--scenario", scenario, "--one-way-ms", str(ms),
           "--out", str(d)]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, timeout=600, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return json.loads((d / "result.json").read_text())


def figure(results: dict, scenario: str, ms: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for station, style in (("rps", "-"), ("rps-paper", "-."), ("pi", "--")):
        r = results.get((station, scenario, ms))
        if r is None or "series" not in r:
            continue
        s = r["series"]
        t0 = s["engaged_vehicle_s"]
        label = LABELS[station]
        ax[0].plot([t - t0 for t in s["tb"]], s["gamma"], style, label=label)
        if station == "rps":
            ax[0].plot([t - t0 for t in s["tb"]], s["gamma_ref"], "k:", label="reference (prefiltered)")
        ax[1].plot([t - t0 for t in s["t_hud"]], s["V"], style, label=label)
        ax[2].plot([t - t0 for t in s["imu_tb"]], s["nz"], style, label=label, lw=0.8)
    ax[0].set_ylabel("flight-path angle [rad]")
    ax[1].set_ylabel("airspeed [m/s]")
    ax[2].set_ylabel("n_z [g]")
    ax[2].set_xlabel("time since engagement [s] (vehicle clock)")
    ax[0].legend(fontsize=8)
    ax[0].set_title(f"ArduPlane SITL, {scenario}, {ms} ms each way ({2 * ms / 1000:g} s round trip)")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="out/bench-sitl")
    ap.add_argument("--jobs", type=int, default=2, help="flights at once (each in its own namespace)")
    ap.add_argument("--img", default=str(ROOT / "docs" / "img" / "real_autopilot"))
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(a.jobs) as pool:
        futures = {f: pool.submit(run, out, *f) for f in FLIGHTS}
    results = {f: fut.result() for f, fut in futures.items()}
    table = {f"{st}_{sc}_{ms}": {k: r.get("metrics", {}).get(k) for k in KEYS} | {"error": r.get("error"),
                                                                                  "rtt_s": r.get("station", {}).get(
                                                                                      "measured_rtt_s")}
             for (st, sc, ms), r in results.items()}
    (out / "table.json").write_text(json.dumps(table, indent=1) + "\n")
    lines = ["| flight | mean abs err last 10 s [rad] | IAE 30 s [rad s] | n_z p-p last 10 s [g] | airspeed [m/s] "
             "| min alt [m] | GUIDED kept | mode after |", "|---|---|---|---|---|---|---|---|"]
    for name, m in table.items():
        if m.get("error"):
            lines.append(f"| {name} | error: {m['error']} |||||||")
            continue
        lines.append(f"| {name} | {m['mean_abs_error_last_10s_rad']:.4f} | {m['iae_30s_after_manoeuvre_start_rad_s']:.3f} "
                     f"| {m['nz_peak_to_peak_last_10s_g']:.3f} | {m['airspeed_min_mps']:.1f}-{m['airspeed_max_mps']:.1f} "
                     f"| {m['altitude_min_m']:.0f} | {m['guided_kept']} | {m['mode_after_exit']} |")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    for sc, ms in {(sc, ms) for _, sc, ms in FLIGHTS}:
        figure(results, sc, ms, Path(a.img) / f"{sc}_{ms}ms.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
