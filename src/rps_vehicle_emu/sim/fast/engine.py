"""One run on the fast engine."""

from __future__ import annotations

import time

import numpy as np

import rps_vehicle_emu.sim.fast.layout as L
from rps_vehicle_emu.sim.config import SimConfig
from rps_vehicle_emu.sim.fast.loop import closed_loop
from rps_vehicle_emu.sim.fast.pack import Scenario, prepare
from rps_vehicle_emu.sim.fast.result import FastResult
from rps_vehicle_emu.sim.fast.support import supports
from rps_vehicle_emu.sim.schedule import LinkSchedule

def warm_up(sc: Scenario) -> float:
    """Load (or compile) the loop kernel for this scenario's argument types on a zero-step copy,
    so that the loop's timing leaves the one-time JIT cost out; returns its wall seconds."""
    P = sc.P.copy()
    P[L.N_STEPS] = 0
    run_pow, run_w, step_tab = sc.tables
    wall0 = time.perf_counter()
    closed_loop(P, sc.up.deliver_t_s[:0], sc.up.packet[:0], sc.down.deliver_t_s[:0], sc.down.packet[:0],
                run_pow, run_w, step_tab, np.zeros((1, len(L.TICK_FIELDS))),
                np.zeros((1, len(L.TRUTH_FIELDS))))
    return time.perf_counter() - wall0


def simulate(sc: Scenario) -> tuple[np.ndarray, np.ndarray, str | None, float]:
    """(tick rows, truth rows, stopped_early, wall seconds of the loop) of a prepared scenario."""
    ticks = np.zeros((sc.n_ticks, len(L.TICK_FIELDS)))
    truth = np.zeros((sc.n_ticks, len(L.TRUTH_FIELDS)))
    run_pow, run_w, step_tab = sc.tables
    warm_up(sc)
    wall0 = time.perf_counter()
    n, stop = closed_loop(sc.P, sc.up.deliver_t_s, sc.up.packet, sc.down.deliver_t_s, sc.down.packet,
                          run_pow, run_w, step_tab, ticks, truth)
    wall = time.perf_counter() - wall0
    return ticks[:n], truth[:n], L.STOP_NAMES[stop], wall


def run(cfg: SimConfig, schedules: tuple[LinkSchedule, LinkSchedule] | None = None) -> FastResult:
    """lockstep.run(cfg) on the kernels (``schedules``: (uplink, downlink) deliveries to use
    instead of the config's link). Raises ValueError when ``supports(cfg)`` gives a reason."""
    reason = supports(cfg)
    if reason is not None:
        raise ValueError(f"fast engine: {reason}")
    sc = prepare(cfg, schedules)
    ticks, truth, stopped, wall = simulate(sc)
    return FastResult(cfg, ticks, truth, sc.unc, stopped, wall, sc.station.predictor, link_counters=sc.link_counters)
