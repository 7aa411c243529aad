"""What quickening buys a pilot: a crossover pilot model flies Case II through total delays
0-2 s, looking at the delayed or the quickened flight-path marker, flying n_yc itself
(controller ``direct``) or commanding gamma to SPASM.

    .venv/bin/python bench/pilot_delay.py [--duration 40] [--out docs/img/pilot_delay.png]
        [--json docs/data/pilot_delay.json] [--from-json]
    .venv/bin/python bench/pilot_delay.py --live    # rps-gcs against rps-emu, 1 s round trip

Each run is the lockstep simulation (the fast engine when numba is installed, the reference
loop's numbers within 1e-9: tests/sim/test_fast_engine.py) of configs/case2.toml (the nonlinear vehicle with the
Case II uncertainties, the history predictor) with ``pilot.source = "model"``; the delay is
split equally between uplink and downlink. Prints one JSON line per run and the markdown table
for docs/results.md; writes the figure and the JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

DELAYS_S = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.25, 1.5, 1.75, 2.0]
# (label, controller, crossover rad/s): the direct pilot crosses over where the crossover
# model's phase margin is 60° without a link (docs/results.md); the pilot commanding SPASM
# flies through the prefilter (ω_n 0.928 rad/s) and SPASM's own lag V/(g c) = 1.67 s, and
# crosses over well below both (47° by the same rule)
MODES = [("direct", "direct", 1.5), ("spasm", "spasm", 0.25)]
LOOKS = ("delayed", "quickened")
LAG_S = 0.1  # the neuromuscular lag (docs/results.md)


def run_one(controller: str, crossover: float, looks_at: str, delay_s: float, duration_s: float) -> dict:
    from rps_sim.config import load_sim_config
    from rps_sim.pilot_metrics import pilot_metrics
    from rps_sim.simulation import simulate

    sets = ["pilot.source=model", f"pilot.model.looks_at={looks_at}", f"pilot.model.crossover_radps={crossover}",
            f"pilot.model.lag_s={LAG_S}", f"controller.kind={controller}", "predictor.kind=history",
            f"link.uplink_delay_s={delay_s / 2}", f"link.downlink_delay_s={delay_s / 2}",
            f"sim.duration_s={duration_s}"]
    r, _engine = simulate(load_sim_config(ROOT / "configs" / "case2.toml", sets))  # the fast engine, where present
    m = pilot_metrics(r)
    return {"controller": controller, "crossover_radps": crossover, "looks_at": looks_at, "delay_s": delay_s, **m}


def onset(rows: list[dict], controller: str, looks_at: str, threshold_rad: float | None = None) -> float | None:
    """The smallest delay from which on every run oscillates (None: none up to 2 s)."""
    sel = sorted((r for r in rows if r["controller"] == controller and r["looks_at"] == looks_at),
                 key=lambda r: r["delay_s"])

    def osc(r):
        return r["pio"] if threshold_rad is None else (r["stopped_early"] is not None
                                                       or r["settled_pp_rad"] > threshold_rad)
    for i, r in enumerate(sel):
        if all(osc(x) for x in sel[i:]):
            return r["delay_s"]
    return None


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    styles = {("direct", "delayed"): ("tab:orange", "o-"), ("direct", "quickened"): ("tab:cyan", "s-"),
              ("spasm", "delayed"): ("tab:red", "o--"), ("spasm", "quickened"): ("tab:blue", "s--")}
    for (ctrl, look), (color, style) in styles.items():
        sel = sorted((r for r in rows if r["controller"] == ctrl and r["looks_at"] == look), key=lambda r: r["delay_s"])
        if not sel:
            continue
        d = [r["delay_s"] for r in sel]
        label = f"{'pilot flies n_yc' if ctrl == 'direct' else 'pilot → SPASM'}, {look} marker"
        axes[0].plot(d, [r["iae_rad_s"] for r in sel], style, color=color, label=label)
        axes[1].semilogy(d, [max(r["settled_pp_rad"], 1e-5) for r in sel], style, color=color, label=label)
    from rps_sim.pilot_metrics import PIO_FRACTION

    axes[1].axhline(PIO_FRACTION * 0.35, color="k", lw=0.8, ls=":", label="PIO threshold (10 % of the step)")
    axes[0].set(xlabel="total link delay (up + down) [s]", ylabel="IAE of γ against the task [rad·s]",
                title="Tracking error")
    axes[1].set(xlabel="total link delay (up + down) [s]", ylabel="settled error peak-to-peak [rad]",
                title="Loop oscillation over the last 10 s")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8, loc="upper left")
    fig.suptitle("Crossover pilot model (τ_e 0.25 s) flying Case II through the link")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def table(rows: list[dict]) -> str:
    from rps_sim.pilot_metrics import PIO_FRACTION

    out = ["| total delay [s] | n_yc, delayed: IAE / settled p-p | n_yc, quickened | SPASM, delayed "
           "| SPASM, quickened |",
           "|---|---|---|---|---|"]
    by = {(r["controller"], r["looks_at"], r["delay_s"]): r for r in rows}
    for d in DELAYS_S:
        cells = []
        for ctrl in ("direct", "spasm"):
            for look in LOOKS:
                r = by.get((ctrl, look, d))
                if r is None:
                    cells.append("—")
                    continue
                mark = " **PIO**" if r["pio"] else ""
                cells.append(f"{r['iae_rad_s']:.2f} / {r['settled_pp_rad']:.3f}{mark}")
        out.append(f"| {d:g} | " + " | ".join(cells) + " |")
    out.append("")
    out.append("| PIO onset (first delay from which every run oscillates) | "
               + " | ".join(f"{ctrl} {look}" for ctrl in ("direct", "spasm") for look in LOOKS) + " |")
    out.append("|---|---|---|---|---|")
    for frac in (0.05, PIO_FRACTION, 0.25):
        vals = [onset(rows, c, lk, frac * 0.35) for c in ("direct", "spasm") for lk in LOOKS]
        out.append(f"| threshold {frac:.0%} of the step | "
                   + " | ".join("none ≤ 2 s" if v is None else f"{v:g} s" for v in vals) + " |")
    return "\n".join(out)


def live(duration_s: float = 30.0) -> None:
    """The same pilot in rps-gcs (pilot.source = "model") against rps-emu on loopback through a
    0.5 s + 0.5 s link, once per marker (bench/gcs_latency.py's flight)."""
    import tempfile

    from gcs_latency import flight  # a sibling: bench/ is on sys.path when this script runs

    with tempfile.TemporaryDirectory() as tmp:
        for look in LOOKS:
            s = flight(Path(tmp) / look, duration_s, [
                "pilot.source=model", "controller.kind=direct", f"pilot.model.crossover_radps={MODES[0][2]}",
                f"pilot.model.lag_s={LAG_S}", f"pilot.model.looks_at={look}", "link.uplink_delay_s=0.5",
                "link.downlink_delay_s=0.5"], link="delay 500ms")
            keys = ("status", "iae_theta_rad_s", "final_abs_error_rad", "n_yc_peak_to_peak_last_5s_g",
                    "measured_rtt_s", "internal_errors")
            print(json.dumps({"looks_at": look, **{k: s[k] for k in keys}}), flush=True)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "pilot_delay.png"))
    ap.add_argument("--json", default=str(ROOT / "docs" / "data" / "pilot_delay.json"))
    ap.add_argument("--delays", default=None, help="comma-separated total delays [s] (default: 0-2 s)")
    ap.add_argument("--from-json", action="store_true", help="redraw the figure and table from --json, no runs")
    ap.add_argument("--live", action="store_true", help="fly the pilot model in rps-gcs against rps-emu instead")
    a = ap.parse_args()
    if a.live:
        live()
        return 0
    if a.from_json:
        rows = json.loads(Path(a.json).read_text())["rows"]
        figure(rows, Path(a.out))
        print(table(rows))
        return 0
    delays = [float(x) for x in a.delays.split(",")] if a.delays else DELAYS_S
    from rps_gcs.pilot.model import PilotModelParams, phase_margin_deg, pio_onset_delay_s

    rows = []
    t0 = time.perf_counter()
    for name, ctrl, wc in MODES:
        for look in LOOKS:
            for d in delays:
                row = run_one(ctrl, wc, look, d, a.duration)
                rows.append(row)
                print(json.dumps(row), flush=True)
    p = PilotModelParams(crossover_radps=MODES[0][2], lag_s=LAG_S)
    model = {"direct_phase_margin_deg": phase_margin_deg(p), "direct_pio_onset_model_s": pio_onset_delay_s(p)}
    print(json.dumps(model))
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps({"rows": rows, "model": model, "command": " ".join(sys.argv),
                                        "wall_s": time.perf_counter() - t0}, indent=1) + "\n")
    figure(rows, Path(a.out))
    print()
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
