"""ArduPlane SITL flights behind docs/real-autopilot.md: rps-gcs and the plain PI, side by side in
one run, through four links, on three manoeuvres.

    ARDUPLANE_BIN=... ARDUPLANE_DEFAULTS=... python bench/sitl_flights.py --out out/bench-sitl [--jobs 2]

Stations: ``rps`` (the shipped configs/gcs_arduplane.toml: SPASM with integral action, the
reference-load surface, the measured horizon, preview "hold"), ``rps-now`` (the same with preview
"now": the station does not extrapolate the pilot's command), ``pi`` (bench/pi_station.py, its
gains tuned for each delay by bench/pi_tuning.py, the same airspeed hold) and ``pi-0.3`` (the same
PI at the old bar's Kp = Ki = 0.3). Links (rps-netem, each
way): 250 ms, 500 ms, 1000 ms, and 500 ms with 50 ms jitter and 2 % loss. Manoeuvres: the
prefiltered 0.08 rad step, the +-0.08 rad doublet (5 s halves), the 0.02-0.5 Hz sweep (30 s).
Each flight is tests/sitl/harness.py (a private network namespace, an observer on SITL's own
port). Writes OUT/table.json, OUT/table.md and one figure per manoeuvre and link into
docs/img/real_autopilot/ (gamma and its reference, airspeed, n_z).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from pi_tuning import A_RAD, DEAD_S, tune  # a sibling: bench/ is on sys.path when this script runs

ROOT = Path(__file__).resolve().parents[1]
HARNESS = ROOT / "tests" / "sitl" / "harness.py"

# (label, station, extra --set for rps-gcs)
VARIANTS = {"rps": ("rps", []), "rps-now": ("rps", ["reference.preview=now"]), "pi": ("pi", []),
            "pi-0.3": ("pi", [])}
# (label, one-way delay [ms], rps-netem spec each way or None for the bare delay)
LINKS = [("250ms", 250, None), ("500ms", 500, None), ("1000ms", 1000, None),
         ("500ms-jitter-loss", 500, "delay 500ms 50ms loss 2%")]
MANOEUVRES = ("step", "doublet", "sweep")
FLIGHTS = [(label, sc, link) for link, _, _ in LINKS for sc in MANOEUVRES for label in VARIANTS]
LABELS = {"rps": "rps-gcs, preview hold (shipped)", "rps-now": "rps-gcs, preview now",
          "pi": "plain PI, tuned per delay, no prediction", "pi-0.3": "plain PI, Kp = Ki = 0.3"}
# the PI at the model-tuned gains rang on SITL (the model's lag is short of the real one), so the
# old bar's Kp = Ki = 0.3 flies too, with the same roll-out and airspeed hold: the better PI is the bar
# the raw command's total change per unit amplitude: the bound is A (tau_up + d) times this
TRAVEL = {"step": 1.0, "doublet": 4.0, "sweep": None}


def run(out: Path, label: str, scenario: str, link: str, gains: dict) -> dict:
    station, sets = VARIANTS[label]
    ms, spec = next((ms, spec) for name, ms, spec in LINKS if name == link)
    d = out / f"{label}_{scenario}_{link}"
    cmd = [sys.executable, str(HARNESS), "--station", station, "--scenario", scenario, "--one-way-ms", str(ms),
           "--out", str(d)]
    if spec:
        cmd += ["--netem", spec]
    if station == "pi":
        kp, ki = (0.3, 0.3) if label == "pi-0.3" else (gains[ms]["kp"], gains[ms]["ki"])
        cmd += ["--pi-kp", str(kp), "--pi-ki", str(ki), "--pi-speed-hold"]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, timeout=600, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return json.loads((d / "result.json").read_text())


def bound(scenario: str, ms: int) -> float | None:
    """A (tau_up + d) x the raw command's travel: the IAE a station that does not extrapolate the
    pilot's command cannot beat on the model (bench/pi_tuning.py)."""
    travel = TRAVEL[scenario]
    return None if travel is None else A_RAD * travel * (ms / 1000.0 + DEAD_S)


def figure(results: dict, scenario: str, link: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for station, style in (("rps", "-"), ("rps-now", "-."), ("pi", "--"), ("pi-0.3", ":")):
        r = results.get((station, scenario, link))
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
    ax[0].set_title(f"ArduPlane SITL, {scenario}, {link} each way")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def row(name: str, r: dict, b: float | None) -> str:
    m = r.get("metrics") or {}
    if r.get("error") or not m.get("engaged"):
        return f"| {name} | error: {r.get('error') or r.get('metrics_error') or 'not engaged'} |||||||||||"
    f = lambda v, d=4: "–" if v is None else f"{v:.{d}f}"  # noqa: E731
    iae = m["iae_30s_after_manoeuvre_start_rad_s"]
    # the noise floor: the last 10 s (a hold after the step or the doublet) as mean |e| over 30 s
    floor = 30.0 * m["mean_abs_error_last_10s_rad"] if b is not None else None
    return (f"| {name} | {f(m['mean_error_last_10s_rad'])} | {f(iae, 3)} | {f(floor, 3)} "
            f"| {f(None if floor is None else iae - floor, 3)} | {f(m['iae_30s_1s_mean_rad_s'], 3)} | {f(b, 3)} "
            f"| {f(m.get('max_abs_error_before_manoeuvre_rad'), 3)} "
            f"| {f(m['nz_peak_to_peak_last_10s_g'], 3)} | {m['airspeed_min_mps']:.1f}–{m['airspeed_max_mps']:.1f} "
            f"| {m['guided_kept']} / {m['mode_after_exit']} | {f(m.get('pitch_taken_after_engaging_s'), 1)} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="out/bench-sitl")
    ap.add_argument("--jobs", type=int, default=2, help="flights at once (each in its own namespace)")
    ap.add_argument("--img", default=str(ROOT / "docs" / "img" / "real_autopilot"))
    ap.add_argument("--only", help="fly only flights matching all of: stations, links, manoeuvres (comma list)")
    ap.add_argument("--table-only", action="store_true", help="fly nothing: the table from OUT's results")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    gains = {ms: tune(ms / 1000.0) for ms in sorted({ms for _, ms, _ in LINKS})}
    (out / "pi_gains.json").write_text(json.dumps(gains, indent=1) + "\n")
    only = set(a.only.split(",")) if a.only else None
    flights = [] if a.table_only else [f for f in FLIGHTS if only is None or only <= set(f)]
    with ThreadPoolExecutor(a.jobs) as pool:
        for fut in [pool.submit(run, out, *f, gains) for f in flights]:
            fut.result()
    # the table from every result on disk (a partial re-run keeps the rest of the same set)
    results = {f: json.loads(p.read_text()) for f in FLIGHTS
               if (p := out / f"{f[0]}_{f[1]}_{f[2]}" / "result.json").exists()}
    table = {f"{st}_{sc}_{link}": {"metrics": r.get("metrics"), "error": r.get("error"),
                                   "rtt_s": (r.get("station") or {}).get("measured_rtt_s"),
                                   "status": (r.get("station") or {}).get("status"),
                                   "bound_rad_s": bound(sc, next(ms for n, ms, _ in LINKS if n == link))}
             for (st, sc, link), r in results.items()}
    (out / "table.json").write_text(json.dumps(table, indent=1) + "\n")
    lines = ["| flight | mean error last 10 s [rad] | IAE 30 s [rad·s] | floor: 30 s × mean \\|e\\| last 10 s "
             "| IAE − floor | IAE 30 s of the 1 s mean [rad·s] | bound A·travel·(τ_up + d) "
             "| max \\|e\\| before the manoeuvre [rad] | n_z p-p last 10 s [g] "
             "| airspeed [m/s] | GUIDED kept / mode after | pitch taken after engaging [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (st, sc, link), r in results.items():
        lines.append(row(f"{st}, {sc}, {link}", r, table[f"{st}_{sc}_{link}"]["bound_rad_s"]))
    (out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    for sc, link in {(sc, link) for _, sc, link in results}:
        figure(results, sc, link, Path(a.img) / f"{sc}_{link}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
