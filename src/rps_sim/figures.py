"""Our versions of the paper's figures (3-13), from one or several SimResults. Matplotlib, Agg."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from rps_gcs.safe_files import write_atomic

DEG = 180.0 / np.pi


def _label(r) -> str:
    f = r.config.file
    eps = f" ε={f.controller.spasm.epsilon:g}" if f.controller.kind == "spasm" else ""
    plant = ", first-order plant" if f.vehicle.model == "first_order" else ""
    return (f"{f.controller.kind.upper()}{eps} / {f.predictor.kind} "
            f"({f.link.uplink_delay_s + f.link.downlink_delay_s:.2f} s{plant})")


def tracking(results, title: str, path: Path) -> None:
    """Figs. 3, 4, 5, 13: flight-path angle against the prefiltered reference."""
    fig, ax = plt.subplots(figsize=(7, 4))
    r0 = results[0]
    ax.plot(r0.array("t_s"), r0.array("theta_ref_rad"), "k-", lw=1.5, label="reference γ_ref (prefiltered)")
    for r, style in zip(results, ["--", "-.", ":", "-"]):
        ax.plot(r.array("t_s"), r.truth_array("gamma_rad"), style, lw=1.5, label=_label(r))
    ax.set(xlabel="time [s]", ylabel="flight-path angle γ [rad]", title=title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def prediction(r, title: str, path: Path) -> None:
    """Figs. 6, 10, 11: true state, delayed telemetry and the prediction, on the station clock.

    The prediction made at t is for t + uplink; the delayed sample shown at t was measured at
    t - downlink - staleness."""
    t = r.array("t_s")
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    rows = [("gamma_rad", "theta_delayed_rad", "theta_pred_rad", "γ [rad]", 0.0),
            ("n_y_g", "n_y_delayed_g", "n_y_pred_g", "Δn_y [g]", 1.0)]
    for ax, (truth, delayed, pred, ylabel, offset) in zip(axes, rows):
        ax.plot(t, r.truth_array(truth) - offset, "k-", lw=1.5, label="vehicle, no delay")
        ax.plot(t, r.array(delayed), "-.", lw=1.2, label="telemetry as received (delayed)")
        ax.plot(t, r.array(pred), "--", lw=1.2, label=f"predicted ({r.config.file.predictor.kind})")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_title(title)
    axes[1].set_xlabel("station time [s]")
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def series(results, attr: str, ylabel: str, title: str, path: Path, offset: float = 0.0) -> None:
    """Figs. 7 (s), 8 and 12 (n_yc), 9 (lambda_hat). A command whose peak is its first tick says so."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for r in results:
        t, y = r.array("t_s"), r.array(attr) + offset
        ax.plot(t, y, lw=1.2, label=_label(r))
        if attr == "u_g":
            _mark_first_tick(ax, t, y)
    ax.set(xlabel="time [s]", ylabel=ylabel, title=title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def _mark_first_tick(ax, t, y) -> None:
    """The first tick's command, when it is the run's peak: the reference previewed over the
    uplink (preview "hold") meets a vehicle at rest, and the switching term answers the whole
    surface at once (docs/results.md, Figures: Fig. 8's spike at t = 0)."""
    if y.size < 2 or int(np.argmax(y)) != 0:
        return
    ax.annotate(f"t = 0: {y[0]:.2f} g for one tick, the step\npreviewed over the uplink (docs/results.md)",
                xy=(t[0], y[0]), xytext=(0.12, 0.93), textcoords="axes fraction", fontsize=7, va="top",
                bbox={"boxstyle": "round", "fc": "white", "alpha": 0.9},
                arrowprops={"arrowstyle": "->", "lw": 0.8})


def run_figures(r, out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    name = r.config.file.name or "run"
    paths = {
        "tracking": out_dir / "tracking.png",
        "prediction": out_dir / "prediction.png",
        "sliding_surface": out_dir / "sliding_surface.png",
        "command": out_dir / "command.png",
        "lambda_hat": out_dir / "lambda_hat.png",
    }
    tracking([r], f"{name}: flight-path angle tracking (cf. Figs. 3-5, 13)", paths["tracking"])
    prediction(r, f"{name}: state prediction (cf. Figs. 6, 10, 11)", paths["prediction"])
    series([r], "s", "s [-]", f"{name}: sliding surface (cf. Fig. 7)", paths["sliding_surface"])
    series([r], "u_g", "n_yc [g]", f"{name}: command n_yc, total g (cf. Figs. 8, 12)", paths["command"],
           offset=1.0)
    series([r], "lambda_hat", "λ̂ [s]", f"{name}: estimated CAS lag (cf. Fig. 9)", paths["lambda_hat"])
    return list(paths.values())


def save_png(fig, path: Path) -> None:
    """The figure as PNG, rendered in memory and written atomically: never through a symlink
    planted at ``path`` (issue 28)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    write_atomic(path, buf.getvalue())
