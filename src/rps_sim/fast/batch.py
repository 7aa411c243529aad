"""Many scenarios at once: chunks of scenarios on a pool of threads, each chunk read from the
reference objects (pack.prepare), simulated by lanes.lanes_kernel in groups of LANES scenarios
(the parameters stacked in arrays; numba, the GIL released) and reduced by metrics.compute (the
columns it reads only). While one thread's chunk is in the kernel, another's Python (prepare,
metrics) runs: the two cores stay busy with both.

run_batch(cfgs) returns, per scenario, the dict metrics.compute gives on lockstep.run(cfg)
(``sim_wall_s``: the scenario's share of its chunk's kernel time). Scenarios the fast engine does
not support run on the reference engine, one after another.
"""

from __future__ import annotations

import math
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

import rps_sim.fast.layout as L
from rps_sim.config import SimConfig
from rps_sim.fast.lanes import LANES, keep_columns, lanes_kernel
from rps_sim.fast.pack import PackedRun, prepare, stack
from rps_sim.fast.support import supports

# what metrics.compute reads: tick columns, then truth columns
KEPT_TICK = np.array([L.T_T_S, L.T_THETA_REF_RAD, L.T_U_G, L.T_LAMBDA_HAT], dtype=np.int64)
KEPT_TRUTH = np.array([L.S_GAMMA_RAD], dtype=np.int64)
KEPT_NAMES = ("t_s", "theta_ref_rad", "u_g", "lambda_hat", "gamma_rad")


@dataclass
class _Columns:
    """The part of a result metrics.compute reads."""

    config: SimConfig
    columns: dict[str, np.ndarray]
    resolved_uncertainty: object
    stopped_early: str | None
    sim_wall_s: float
    predictor: object
    link_counters: dict = field(default_factory=dict)
    measured_link: object = None

    def array(self, name: str) -> np.ndarray:
        return self.columns[name]

    truth_array = array


def _lane_key(sc: PackedRun) -> tuple:
    """What the scenarios of one lanes_kernel group share (their tick count follows)."""
    return tuple(float(sc.P[k]) for k in (L.PLANT_KIND, L.DT, L.N_STEPS, L.SPT, L.SPTM))


_buffers = threading.local()


def _lane_buffers(n_ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """This thread's (ticks, truth) for lanes_kernel, [LANES, n_ticks, fields]: reused, since fresh
    ones (7 MB for 20 s) cost their page faults in every chunk."""
    held = getattr(_buffers, "lanes", None)
    if held is None or held[0].shape[1] != n_ticks:
        held = (np.empty((LANES, n_ticks, len(L.ROW_FIELDS))), np.empty((LANES, n_ticks, len(L.TRUTH_FIELDS))))
        _buffers.lanes = held
    return held


def simulate_lanes(scs: list[PackedRun]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(ticks, truth, rows filled, stop codes) of the scenarios (<= LANES of them, one _lane_key), on
    lanes_kernel: lane j is scs[j]; ticks and truth are this thread's buffers, good until its next call."""
    assert 0 < len(scs) <= LANES and len({_lane_key(s) for s in scs}) == 1
    ticks, truth = _lane_buffers(scs[0].n_ticks)
    n_rows, stops = np.zeros(LANES, dtype=np.int64), np.zeros(LANES, dtype=np.int64)
    lanes_kernel(*stack(scs), ticks, truth, n_rows, stops)
    return ticks, truth, n_rows, stops


def simulate_batch(scs: list[PackedRun]) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(kept columns [n, 5, rows], rows filled, stop codes, kernel wall seconds), on this thread: the
    scenarios in lane groups of one _lane_key. A scenario's columns past its rows filled are not set."""
    n_max = max(s.n_ticks for s in scs)
    kept = np.empty((len(scs), len(KEPT_NAMES), n_max))  # a column contiguous: metrics read columns
    n_rows, stops = np.zeros(len(scs), dtype=np.int64), np.zeros(len(scs), dtype=np.int64)
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(scs):
        groups.setdefault(_lane_key(s), []).append(i)
    wall0 = time.perf_counter()
    for members in groups.values():
        for g in range(0, len(members), LANES):
            part = np.array(members[g:g + LANES], dtype=np.int64)
            ticks, truth, rows, codes = simulate_lanes([scs[i] for i in part])
            keep_columns(ticks, truth, rows, KEPT_TICK, KEPT_TRUTH, kept, part)
            n_rows[part], stops[part] = rows[:len(part)], codes[:len(part)]
    return kept, n_rows, stops, time.perf_counter() - wall0


def _chunk(cfgs: list[SimConfig]) -> tuple[list[dict], dict]:
    """prepare, the kernel and metrics.compute for one chunk: (metrics dicts, wall seconds of each)."""
    from rps_sim.metrics import compute

    t0 = time.perf_counter()
    scs = [prepare(c) for c in cfgs]
    t1 = time.perf_counter()
    kept, n_rows, stops, kernel_s = simulate_batch(scs)
    share = kernel_s / len(scs)
    t2 = time.perf_counter()
    out = []
    for j, sc in enumerate(scs):
        cols = {name: kept[j, k, :n_rows[j]] for k, name in enumerate(KEPT_NAMES)}
        measured = sc.measured.estimates[n_rows[j] - 1] if sc.measured is not None and n_rows[j] else None
        out.append(compute(_Columns(sc.cfg, cols, sc.unc, L.STOP_NAMES[stops[j]], share, sc.station.predictor,
                                    sc.link_counters, measured)))
    return out, {"prepare_s": t1 - t0, "kernel_s": kernel_s, "metrics_s": time.perf_counter() - t2}


# Scenarios per chunk: small chunks keep a chunk's arrays in cache and let the threads' Python parts
# (prepare, metrics) interleave with the kernels finely; 8 was the best of 4 to 125 measured with
# bench/fast_engine.py --chunk (docs/notebook/performance-history.md).
CHUNK = 8


def default_threads() -> int:
    """The threads run_batch uses when not told: the cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def run_batch(cfgs: list[SimConfig], threads: int | None = None, timings: dict | None = None,
              chunk: int | None = None) -> list[dict]:
    """metrics.compute's dict for each config, in order. ``threads``: the pool's threads (default
    default_threads()); ``chunk``: scenarios per chunk (default CHUNK, fewer when the batch is small).
    ``timings``, when given, receives prepare_s, kernel_s, metrics_s (each summed over the chunks,
    so with threads > 1 they add up to more than the wall time), reference_s (the fallbacks) and
    wall_s."""
    from rps_sim.lockstep import run as reference_run
    from rps_sim.metrics import compute

    wall0 = time.perf_counter()
    threads = max(1, threads or default_threads())
    clock = {"prepare_s": 0.0, "kernel_s": 0.0, "metrics_s": 0.0, "reference_s": 0.0}
    fast = [i for i, c in enumerate(cfgs) if supports(c) is None]
    out: list[dict | None] = [None] * len(cfgs)
    if fast:
        size = chunk or min(CHUNK, max(1, math.ceil(len(fast) / threads)))
        parts = [fast[k:k + size] for k in range(0, len(fast), size)]
        if threads == 1 or len(parts) == 1:
            results = [_chunk([cfgs[i] for i in part]) for part in parts]
        else:
            with ThreadPoolExecutor(max_workers=threads, thread_name_prefix="rps-batch") as pool:
                results = list(pool.map(_chunk, ([cfgs[i] for i in part] for part in parts)))
        for part, (metrics, spent) in zip(parts, results, strict=True):
            for i, m in zip(part, metrics, strict=True):
                out[i] = m
            for k, v in spent.items():
                clock[k] += v
    t0 = time.perf_counter()
    for i, c in enumerate(cfgs):
        if out[i] is None:
            out[i] = compute(reference_run(c))
    clock["reference_s"] = time.perf_counter() - t0
    clock["wall_s"] = time.perf_counter() - wall0
    if timings is not None:
        timings.update(clock)
    return out
