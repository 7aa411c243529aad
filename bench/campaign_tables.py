"""Markdown tables of a finished campaign (docs/results.md, "Campaigns"), from its results.parquet.

Grid axes: rows the first axis, columns the second, one table per value of a third; each cell the
IAE [rad·s] and the status's letter (s settled, l limit cycle, d diverged, n nan, e error).
Monte Carlo: the status counts and the IAE's spread. Throughput from campaign.json.

    .venv/bin/python bench/campaign_tables.py out/campaigns/delay_vs_estimate_error
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

LETTER = {"settled": "s", "limit_cycle": "l", "diverged": "d", "nan": "n", "error": "e"}


def grid(rows: list[dict], x: str, y: str) -> list[str]:
    xs = sorted({r[x] for r in rows}, key=lambda v: (isinstance(v, str), v))
    ys = sorted({r[y] for r in rows}, key=lambda v: (isinstance(v, str), v))
    cell = {(r[x], r[y]): r for r in rows}
    out = [f"| {x} \\ {y} | " + " | ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in ys) + " |",
           "|---|" + "---|" * len(ys)]
    for a in xs:
        parts = []
        for b in ys:
            r = cell.get((a, b))
            iae = r.get("iae_theta_rad_s") if r else None
            parts.append("–" if r is None else f"{iae:.3f} {LETTER.get(r['status'], '?')}" if iae is not None
                         else LETTER.get(r["status"], "?"))
        out.append(f"| {a:g} | " + " | ".join(parts) + " |" if isinstance(a, float)
                   else f"| {a} | " + " | ".join(parts) + " |")
    return out


def monte_carlo(rows: list[dict]) -> list[str]:
    st = Counter(r["status"] for r in rows)
    iae = np.array([r["iae_theta_rad_s"] for r in rows if r.get("iae_theta_rad_s") is not None])
    return [f"statuses: {dict(st)}",
            f"IAE [rad·s]: min {iae.min():.3f}, 5 % {np.percentile(iae, 5):.3f}, median {np.median(iae):.3f}, "
            f"95 % {np.percentile(iae, 95):.3f}, max {iae.max():.3f} ({len(iae)} rows)"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    a = ap.parse_args()
    rows = pq.read_table(a.dir / "results.parquet").to_pylist()
    meta = json.loads((a.dir / "campaign.json").read_text())
    axes = [ax["key"] for ax in meta["spec"].get("axis", []) if ax.get("distribution") is None]
    print(f"{meta['scenario_count']} scenarios, {meta['scenario_seconds_simulated']:.0f} scenario-s run in "
          f"{meta['run_wall_s']:.1f} s ({meta['throughput_scenario_s_per_wall_s']:.0f} scenario-s per wall second; "
          f"{meta['wall_s']:.1f} s with the cluster's start), {meta['workers']} workers, engine {meta['engine']}, "
          f"statuses {meta['statuses']}\n")
    if len(axes) >= 2:
        thirds = sorted({r[axes[2]] for r in rows}) if len(axes) > 2 else [None]
        for v in thirds:
            sub = [r for r in rows if v is None or r[axes[2]] == v]
            if v is not None:
                print(f"{axes[2]} = {v}:\n")
            print("\n".join(grid(sub, axes[0], axes[1])) + "\n")
    else:
        print("\n".join(monte_carlo(rows)))


if __name__ == "__main__":
    main()
