"""``rps-sim plot DIR``: a campaign's figures, from results.parquet alone (the axes' kinds ride
in its schema, table.py). Two or more grid axes: heatmaps of IAE and of the status over the
first two (the median IAE and the most common status where a cell holds several rows), one pair
per value of a third axis (up to six values; further axes pooled). One grid
axis: IAE along it and the "margin curve", the status along it. Monte Carlo draws: the IAE
histogram with its CDF, and the status counts."""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap

from rps_sim.campaign.table import read_results
from rps_sim.figures import save_png

STATUSES = ("settled", "limit_cycle", "diverged", "nan", "error")
COLOURS = ("#2ca02c", "#ff7f0e", "#d62728", "#9467bd", "#222222")
IAE = "iae_theta_rad_s"
MAX_LABELLED_CELLS = 150  # a heatmap with more cells than this is read by its colours alone
MAX_FACETS = 6  # a third grid axis with more values than this is pooled into the cells


@dataclass(frozen=True)
class ColourScale:
    """A heatmap's colour scale: [vmin, vmax], where it came from, the data's range, and which
    ends the data overrun (matplotlib's colour bar ``extend``)."""

    vmin: float
    vmax: float
    source: str
    data_range: tuple[float, float] | None

    @property
    def extend(self) -> str:
        if self.data_range is None:
            return "neither"
        below, above = self.data_range[0] < self.vmin, self.data_range[1] > self.vmax
        return {(False, False): "neither", (True, False): "min", (False, True): "max"}.get((below, above), "both")

    def label(self, metric: str) -> str:
        cells = ("no finite cell" if self.data_range is None else
                 f"cells {self.data_range[0]:.4g} to {self.data_range[1]:.4g}")
        return f"{metric} (median)\nscale {self.vmin:.4g} to {self.vmax:.4g} ({self.source})\n{cells}"


def iae_scale(cells, vmin: float | None = None, vmax: float | None = None) -> ColourScale:
    """The IAE heatmap's scale: ``vmin`` (the spec's plot.iae_vmin) or 0, to ``vmax`` (plot.iae_vmax)
    or the largest finite cell; never empty (a map with no cell above the low end spans 1)."""
    finite = np.asarray(cells, dtype=float)
    finite = finite[np.isfinite(finite)]
    data = (float(finite.min()), float(finite.max())) if finite.size else None
    lo = 0.0 if vmin is None else float(vmin)
    hi = float(vmax) if vmax is not None else (data[1] if data else lo + 1.0)
    if hi <= lo:
        hi = lo + 1.0
    upper = ("plot.iae_vmax" if vmax is not None else
             "the largest cell" if data and hi == data[1] else "the low end + 1")
    source = f"{'plot.iae_vmin' if vmin is not None else '0'} to {upper}"
    return ColourScale(lo, hi, source, data)


def status_norm() -> BoundaryNorm:
    """The status map's fixed categories: STATUSES[i] is colour COLOURS[i] whatever the data holds."""
    return BoundaryNorm(np.arange(len(STATUSES) + 1) - 0.5, len(STATUSES))


def _iae(r: dict[str, Any]) -> float:
    v = r.get(IAE)
    return float(v) if v is not None else float("nan")


def _cells(rows, x: str, y: str):
    """(x values, y values, {(xi, yi): rows}) of the grid the rows cover."""
    xs, ys = sorted({r[x] for r in rows}), sorted({r[y] for r in rows})
    cells = defaultdict(list)
    for r in rows:
        cells[(xs.index(r[x]), ys.index(r[y]))].append(r)
    return xs, ys, cells


def _ticks(ax, xs, ys) -> None:
    ax.set_xticks(range(len(xs)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xs], rotation=45)
    ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v) for v in ys])


def heatmaps(rows, x: str, y: str, title: str, figs: Path, suffix: str = "",
             scale: dict[str, float | None] | None = None) -> list[Path]:
    """The IAE and status heatmaps over x and y; ``scale``: the spec's [plot] (iae_vmin, iae_vmax)."""
    xs, ys, cells = _cells(rows, x, y)
    iae = np.full((len(ys), len(xs)), np.nan)
    status = np.full((len(ys), len(xs)), np.nan)
    for (i, j), rs in cells.items():
        vals = [_iae(r) for r in rs if np.isfinite(_iae(r))]
        iae[j, i] = np.median(vals) if vals else np.nan
        common = Counter(r["status"] for r in rs).most_common(1)[0][0]
        status[j, i] = STATUSES.index(common) if common in STATUSES else np.nan
    sc = iae_scale(iae, (scale or {}).get("iae_vmin"), (scale or {}).get("iae_vmax"))
    out = []
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    im = ax.imshow(iae, origin="lower", aspect="auto", cmap="viridis", vmin=sc.vmin, vmax=sc.vmax)
    fig.colorbar(im, ax=ax, label=sc.label(IAE), extend=sc.extend)
    if iae.size <= MAX_LABELLED_CELLS:
        for (j, i), v in np.ndenumerate(iae):
            if np.isfinite(v):
                ax.text(i, j, f"{v:.3g}", ha="center", va="center", fontsize=6, color="white")
    _ticks(ax, xs, ys)
    ax.set(xlabel=x, ylabel=y, title=f"{title}: IAE")
    out.append(_save(fig, figs / f"heatmap_iae{suffix}.png"))
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    im = ax.imshow(status, origin="lower", aspect="auto", cmap=ListedColormap(COLOURS), norm=status_norm())
    fig.colorbar(im, ax=ax, ticks=range(len(STATUSES)), label="status (fixed categories)").ax.set_yticklabels(STATUSES)
    for (i, j), rs in cells.items():
        ax.text(i, j, Counter(r["status"] for r in rs).most_common(1)[0][0].replace("_", "\n"),
                ha="center", va="center", fontsize=7, color="white")
    _ticks(ax, xs, ys)
    ax.set(xlabel=x, ylabel=y, title=f"{title}: status (most common per cell)")
    out.append(_save(fig, figs / f"heatmap_status{suffix}.png"))
    return out


def curves(rows, x: str, title: str, figs: Path) -> list[Path]:
    xs = sorted({r[x] for r in rows})
    numeric = all(isinstance(v, (int, float)) for v in xs)
    pos = (lambda v: v) if numeric else xs.index
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.plot([pos(r[x]) for r in rows], [_iae(r) for r in rows], ".", alpha=0.5, label="scenarios")
    finite = [[_iae(r) for r in rows if r[x] == v and np.isfinite(_iae(r))] for v in xs]
    med = [float(np.median(f)) if f else np.nan for f in finite]  # a value where every run failed: a gap
    ax.plot([pos(v) for v in xs], med, "-o", label="median")
    ax.set(xlabel=x, ylabel=IAE, title=f"{title}: IAE along {x}")
    ax.legend()
    out = [_save(fig, figs / "curve_iae.png")]
    fig, ax = plt.subplots(figsize=(7, 3), layout="constrained")
    for s, c in zip(STATUSES, COLOURS):
        pts = [pos(r[x]) for r in rows if r["status"] == s]
        ax.plot(pts, [STATUSES.index(s)] * len(pts), "s", color=c, markersize=8, linestyle="none")
    ax.set_yticks(range(len(STATUSES)), STATUSES)
    ax.set(xlabel=x, title=f"{title}: margin curve (status along {x})")
    if not numeric:
        ax.set_xticks(range(len(xs)), [str(v) for v in xs])
    out.append(_save(fig, figs / "margin_curve.png"))
    return out


def distribution(rows, title: str, figs: Path) -> list[Path]:
    iae = np.array([_iae(r) for r in rows])
    iae = np.sort(iae[np.isfinite(iae)])
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    if iae.size:
        ax.hist(iae, bins=min(50, max(5, iae.size // 10)), color="#1f77b4", alpha=0.7)
        cdf = ax.twinx()
        cdf.plot(iae, np.arange(1, iae.size + 1) / iae.size, color="k")
        cdf.set_ylabel("CDF")
    ax.set(xlabel=IAE, ylabel="scenarios", title=f"{title}: IAE over {len(rows)} scenarios")
    out = [_save(fig, figs / "iae_histogram.png")]
    counts = Counter(r["status"] for r in rows)
    names = [s for s in STATUSES if counts[s]] + sorted(set(counts) - set(STATUSES))
    fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
    bars = ax.bar(names, [counts[s] for s in names],
                  color=[COLOURS[STATUSES.index(s)] if s in STATUSES else "grey" for s in names])
    ax.bar_label(bars)
    ax.set(ylabel="scenarios", title=f"{title}: status counts")
    out.append(_save(fig, figs / "status_counts.png"))
    return out


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    save_png(fig, path)  # never through a planted symlink
    plt.close(fig)
    return path


def plot_campaign(out_dir: Path) -> list[Path]:
    """Write DIR/figures/*.png from DIR/results.parquet; returns the files written."""
    path = out_dir / "results.parquet"
    if not path.is_file():
        raise ValueError(f"{out_dir}: no results.parquet (run rps-sim campaign SPEC --out {out_dir} first)")
    table, meta = read_results(path)
    rows = table.to_pylist()
    if not rows:
        raise ValueError(f"{path}: no scenarios in the table")
    grid = [a["key"] for a in meta.get("axes", []) if a["kind"] == "grid"]
    title = meta.get("name") or out_dir.name
    scale = meta.get("plot") or {}
    written = []
    if len(grid) >= 3 and len(third := sorted({r[grid[2]] for r in rows}, key=str)) <= MAX_FACETS:
        for v in third:  # one pair per value of the third axis (known vs measured, say); the rest pooled
            written += heatmaps([r for r in rows if r[grid[2]] == v], grid[0], grid[1], f"{title}, {grid[2]} = {v}",
                                out_dir / "figures", f"_{grid[2]}={v}", scale)
    elif len(grid) >= 2:
        written += heatmaps(rows, grid[0], grid[1], title, out_dir / "figures", scale=scale)
    elif len(grid) == 1:
        written += curves(rows, grid[0], title, out_dir / "figures")
    if meta.get("draws", 1) > 1 or any(a["kind"] == "monte_carlo" for a in meta.get("axes", [])) or not grid:
        written += distribution(rows, title, out_dir / "figures")
    return written
