"""One run on the fast engine (the kernel of lanes.py, given one scenario)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

import rps_sim.fast.layout as L
from rps_sim.config import SimConfig
from rps_sim.fast.lanes import lanes_kernel
from rps_sim.fast.pack import PackedRun, prepare, stack
from rps_sim.fast.result import FastResult
from rps_sim.fast.support import supports
from rps_sim.schedule import LinkSchedule


def _kernel(sc: PackedRun, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, int, float]:
    """lanes_kernel on this one scenario with the parameters P: (ticks, truth, rows, stop code, wall s)."""
    ticks = np.zeros((1, sc.n_ticks, len(L.ROW_FIELDS)))
    truth = np.zeros((1, sc.n_ticks, len(L.TRUTH_FIELDS)))
    n_rows, stops = np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
    args = stack([dataclasses.replace(sc, P=P)])
    wall0 = time.perf_counter()
    lanes_kernel(*args, ticks, truth, n_rows, stops)
    return ticks[0], truth[0], int(n_rows[0]), int(stops[0]), time.perf_counter() - wall0


def warm_up(sc: PackedRun) -> float:
    """Load (or compile) the kernel for this scenario's argument types on a zero-step copy, so that
    the loop's timing leaves the one-time JIT cost out; returns its wall seconds."""
    P = sc.P.copy()
    P[L.N_STEPS] = 0
    return _kernel(sc, P)[-1]


def simulate(sc: PackedRun) -> tuple[np.ndarray, np.ndarray, str | None, float]:
    """(tick rows, truth rows, stopped_early, wall seconds of the loop) of a prepared scenario."""
    warm_up(sc)
    ticks, truth, n, stop, wall = _kernel(sc, sc.P)
    return ticks[:n], truth[:n], L.STOP_NAMES[stop], wall


def run(cfg: SimConfig, schedules: tuple[LinkSchedule, LinkSchedule] | None = None) -> FastResult:
    """lockstep.run(cfg) on the kernels (``schedules``: (uplink, downlink) deliveries to use
    instead of the config's link). Raises ValueError when ``supports(cfg)`` gives a reason."""
    reason = supports(cfg)
    if reason is not None:
        raise ValueError(f"fast engine: {reason}")
    sc = prepare(cfg, schedules)
    ticks, truth, stopped, wall = simulate(sc)
    measured = sc.measured.estimates[len(ticks) - 1] if sc.measured is not None and len(ticks) else None
    return FastResult(cfg, ticks, truth, sc.unc, stopped, wall, sc.station.predictor, link_counters=sc.link_counters,
                      measured_link=measured)
