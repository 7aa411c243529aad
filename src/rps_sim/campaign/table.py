"""The campaign's rows and files: one Parquet part per finished chunk (DIR/parts/), written
atomically (a temporary file renamed into place), and the results table built from them.

A row: ``scenario`` (index), ``seed`` (its sim.seed), every axis and tied key (named by its
key), ``status`` (the run's status, docs/results.md, or ``error``), ``error`` (the text, or
null), then every scalar of metrics.json; nested tables flattened with ``_``
(``uncertainty_delta_lift``: the value the run used), the Phi/Theta matrices left out.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from rps_gcs.safe_files import exclusive_temp
from rps_sim.campaign.scenarios import Scenario

META_KEY = b"rps.campaign"
_LEFT_OUT = ("Phi", "Theta", "seed", "status")  # matrices; seed and status are the row's own columns


def flatten(metrics: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        if not prefix and k in _LEFT_OUT:
            continue
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}_"))
        elif not isinstance(v, (list, tuple)):
            out[f"{prefix}{k}"] = v
    return out


def row(scenario: Scenario, outcome: dict[str, Any]) -> dict[str, Any]:
    m = outcome["metrics"]
    r = {"scenario": scenario.index, "seed": scenario.seed, **dict(scenario.values),
         "status": "error" if m is None else m["status"], "error": outcome["error"]}
    if m is not None:
        r.update({k: v for k, v in flatten(m).items() if k not in r})
    return r


def _atomic_write(table: pa.Table, path: Path) -> None:
    fd, tmp = exclusive_temp(path)  # O_EXCL: never a planted file or symlink (issue 28)
    try:
        with os.fdopen(fd, "wb") as f:
            pq.write_table(table, f)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_part(parts_dir: Path, rows: list[dict[str, Any]]) -> Path:
    """One finished chunk; named by its first scenario (never one a part already holds)."""
    parts_dir.mkdir(parents=True, exist_ok=True)
    path = parts_dir / f"part-{min(r['scenario'] for r in rows):07d}.parquet"
    _atomic_write(pa.Table.from_pylist(rows), path)
    return path


def part_files(parts_dir: Path) -> list[Path]:
    return sorted(parts_dir.glob("part-*.parquet")) if parts_dir.is_dir() else []


def set_aside_damaged(parts_dir: Path) -> list[Path]:
    """Rename every part Parquet cannot read (truncated, random bytes, empty: a disk that filled
    or a copy that broke) to ``part-x.parquet.damaged``, so the resume re-runs its scenarios
    instead of stopping at "magic bytes not found" until someone deletes it by hand (issue 28).
    Returns the new names; the bytes are kept for whoever wants to look."""
    moved = []
    for p in part_files(parts_dir):
        try:
            pq.read_table(p, columns=["scenario"])
        except (pa.ArrowException, OSError, KeyError):  # ArrowInvalid, no "scenario" column
            aside = p.with_name(p.name + ".damaged")
            os.replace(p, aside)
            moved.append(aside)
    return moved


def finished(parts_dir: Path) -> set[int]:
    """The scenarios the parts hold (a half-written temporary file is not a part)."""
    done: set[int] = set()
    for p in part_files(parts_dir):
        done |= set(pq.read_table(p, columns=["scenario"]).column("scenario").to_pylist())
    return done


def combine(parts_dir: Path, columns_first: list[str]) -> pa.Table:
    """Every part in one table, one row per scenario in index order; ``columns_first`` lead."""
    tables = [pq.read_table(p) for p in part_files(parts_dir)]
    if not tables:
        return pa.table({c: pa.array([], pa.null()) for c in columns_first})
    t = pa.concat_tables(tables, promote_options="permissive").sort_by("scenario")
    names = [c for c in columns_first if c in t.column_names]
    return t.select(names + [c for c in t.column_names if c not in names])


def write_results(table: pa.Table, path: Path, meta: dict[str, Any]) -> None:
    """results.parquet; ``meta`` (the spec's axes) rides in the schema, so plots need the table only."""
    schema_meta = dict(table.schema.metadata or {}) | {META_KEY: json.dumps(meta).encode()}
    _atomic_write(table.replace_schema_metadata(schema_meta), path)


def read_results(path: Path) -> tuple[pa.Table, dict[str, Any]]:
    t = pq.read_table(path)
    return t, json.loads((t.schema.metadata or {}).get(META_KEY, b"{}"))
