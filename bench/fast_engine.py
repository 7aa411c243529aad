"""Lockstep speed: the fast engine (rps_sim.fast) against the reference loop.

    .venv/bin/python bench/fast_engine.py [--runs 5] [--sizes 50,200,500] [--threads 1,2] [--repeats 3]
                                          [--chunk N] [--skip-compile] [--batch-only]
    .venv/bin/python bench/fast_engine.py --split   # where a Case II run's time goes (variants)
    .venv/bin/python bench/fast_engine.py --diff    # the largest |fast - reference| per case file
    .venv/bin/python bench/fast_engine.py --plant   # plant.lanes_step alone: ns a step and a lane-step
    .venv/bin/python bench/fast_engine.py --scenario-cost   # a batch scenario's ms on one thread

Prints one JSON line per measurement:
- ``compile``: a fresh process's first fast run, with an empty numba cache (the JIT compile) and
  with the cache this checkout already holds (``cache=True``: what later processes pay);
- ``case``: per case file, the real-time factor of one reference run and of the fast engine (median
  of --runs), the loop's wall time only (as SimResult.sim_wall_s), plus the fast loop's CPU time;
- ``batch``: run_batch on N Case II scenarios of 20 s (uncertainty.mode=random, seeds 0..N-1) per
  thread count, --repeats times: scenario-seconds per wall second of the whole call (prepare +
  kernel + metrics; best and median), with the best run's split (prepare_s, kernel_s, metrics_s
  are summed over the chunks, so with 2 threads they add up to more than the wall time), and
  ``host_probe_ms``: a fixed pure-Python loop timed just before (the machine's speed of the moment).
- ``split`` (--split only): the fast loop's best wall time of 15 runs on Case II variants that
  switch parts off (predictor, disturbances, the nonlinear plant), to see what costs what.
- ``plant`` (--plant only): plant.lanes_step alone, 20 000 steps of LANES Case II scenarios.
- ``scenario_cost`` (--scenario-cost only): one thread, ms a scenario: the kernel (simulate_batch on
  64 Case II scenarios) per SPLIT variant, and prepare + kernel + metrics (batch._chunk) for the base.
Each line carries os.getloadavg() and the UTC time at its end: the machine is shared, its speed wanders.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = ("case1", "case2", "case3_short", "case3_long")
FIRST_RUN = """
import time, json
t0 = time.perf_counter()
from rps_sim.config import load_sim_config
from rps_sim.fast import run, run_batch
cfg = load_sim_config("configs/case2.toml", ["sim.duration_s=1"])
t1 = time.perf_counter(); run(cfg); t2 = time.perf_counter(); run(cfg); t3 = time.perf_counter()
run_batch([cfg, cfg], threads=2); t4 = time.perf_counter(); run_batch([cfg, cfg], threads=2); t5 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_run_s": t2 - t1, "second_run_s": t3 - t2,
                  "first_batch_s": t4 - t3, "second_batch_s": t5 - t4}))
"""


def host_probe_ms() -> float:
    """A fixed pure-Python loop's best time of 3 [ms]: how fast this shared machine runs right now
    (its speed wanders by up to ~1.8x over minutes: other tenants on the host), beside each batch row."""
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        sum(i * i for i in range(300_000))
        best = min(best, time.perf_counter() - t0)
    return round(1e3 * best, 2)


def emit(kind: str, **fields) -> None:
    print(json.dumps({"kind": kind, **fields, "load_average": [round(v, 2) for v in os.getloadavg()],
                      "utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())}), flush=True)


def compile_times() -> None:
    """The JIT compile in a fresh process: empty cache vs this checkout's cache."""
    with tempfile.TemporaryDirectory() as cold:
        for label, env in (("empty_cache", {"NUMBA_CACHE_DIR": cold}), ("warm_cache", {})):
            p = subprocess.run([sys.executable, "-c", FIRST_RUN], cwd=ROOT, env=os.environ | env,
                               capture_output=True, text=True, check=True)
            emit("compile", cache=label, **{k: round(v, 3) for k, v in json.loads(p.stdout).items()})


def case_speed(runs: int) -> None:
    from rps_sim.config import load_sim_config
    from rps_sim.fast.single_run import simulate
    from rps_sim.fast.pack import prepare
    from rps_sim.lockstep import run

    for case in CASES:
        cfg = load_sim_config(ROOT / "configs" / f"{case}.toml")
        dur = cfg.file.sim.duration_s
        ref_wall = run(cfg).sim_wall_s
        sc = prepare(cfg)
        simulate(sc)  # compiled (or loaded from the cache) outside the timing
        walls, cpus = [], []
        for _ in range(runs):
            c0 = time.process_time()
            walls.append(simulate(sc)[3])
            cpus.append(time.process_time() - c0)
        emit("case", config=f"configs/{case}.toml", sim_s=dur, reference_wall_s=round(ref_wall, 4),
             reference_realtime=round(dur / ref_wall, 1), fast_wall_s_median=round(statistics.median(walls), 5),
             fast_realtime_median=round(dur / statistics.median(walls), 1),
             fast_realtime_best=round(dur / min(walls), 1),
             fast_realtime_cpu_median=round(dur / statistics.median(cpus), 1), runs=runs)


def batch_speed(sizes: list[int], threads: list[int], repeats: int, chunk: int | None) -> None:
    from rps_sim.config import load_sim_config
    from rps_sim.fast import run_batch

    base = load_sim_config(ROOT / "configs" / "case2.toml", ["sim.duration_s=1"])
    run_batch([base, base], threads=max(threads))  # compiled (or loaded) outside the timing
    for n in sizes:
        cfgs = [load_sim_config(ROOT / "configs" / "case2.toml", [f"sim.seed={s}", "uncertainty.mode=random"])
                for s in range(n)]
        scen_s = sum(c.file.sim.duration_s for c in cfgs)
        for th in threads:
            runs, probe = [], host_probe_ms()
            for _ in range(repeats):
                timings: dict = {}
                c0 = time.process_time()
                t0 = time.perf_counter()
                run_batch(cfgs, threads=th, timings=timings, chunk=chunk)
                runs.append((time.perf_counter() - t0, time.process_time() - c0, timings))
            walls = sorted(r[0] for r in runs)
            wall, cpu, timings = min(runs, key=lambda r: r[0])
            emit("batch", scenarios=n, scenario_s=scen_s, threads=th, chunk=chunk or "auto", repeats=repeats,
                 wall_s_best=round(wall, 3), wall_s_median=round(statistics.median(walls), 3), cpu_s=round(cpu, 3),
                 **{k: round(v, 3) for k, v in timings.items() if k != "wall_s"},
                 scenario_s_per_wall_s_best=round(scen_s / wall),
                 scenario_s_per_wall_s_median=round(scen_s / statistics.median(walls)),
                 scenario_s_per_cpu_s=round(scen_s / cpu), host_probe_ms=probe)


SPLIT = ([], ["predictor.kind=paper"], ["predictor.kind=none"], ["uncertainty.enabled=false"],
         ["uncertainty.enabled=false", "predictor.kind=none"], ["vehicle.model=first_order", "predictor.kind=none"])


def split_speed(reps: int = 15) -> None:
    from rps_sim.config import load_sim_config
    from rps_sim.fast.single_run import simulate
    from rps_sim.fast.pack import prepare

    for sets in SPLIT:
        sc = prepare(load_sim_config(ROOT / "configs" / "case2.toml", sets))
        simulate(sc)
        best = min(simulate(sc)[3] for _ in range(reps))
        emit("split", config="configs/case2.toml", overrides=sets, loop_ms_best=round(1e3 * best, 2), runs=reps)


def scenario_cost(reps: int = 4) -> None:
    """One thread, a scenario's cost in a batch: ``simulate_batch`` on 64 prepared Case II scenarios
    (random uncertainty; the kernel, ms a scenario, best of ``reps``) for each SPLIT variant, and for
    the base case ``batch._chunk`` on 32 (prepare + kernel + metrics). Runs of two checkouts
    alternated, one process each, compare two versions of the engine on this wandering machine."""
    from rps_sim.config import load_sim_config
    from rps_sim.fast.batch import _chunk, simulate_batch
    from rps_sim.fast.pack import prepare

    for sets in SPLIT:
        cfgs = [load_sim_config(ROOT / "configs" / "case2.toml", [f"sim.seed={i}", "uncertainty.mode=random", *sets])
                for i in range(64)]
        scs = [prepare(c) for c in cfgs]
        simulate_batch(scs[:8])  # compiled (or loaded) outside the timing
        kernel = min(simulate_batch(scs)[3] for _ in range(reps)) / len(scs)
        row = {"overrides": sets, "kernel_ms": round(1e3 * kernel, 4)}
        if not sets:
            best = float("inf")
            for _ in range(reps):
                t0 = time.perf_counter()
                _chunk(cfgs[:32])
                best = min(best, time.perf_counter() - t0)
            row["chunk_ms"] = round(1e3 * best / 32, 4)
        emit("scenario_cost", threads=1, **row, host_probe_ms=host_probe_ms())


def plant_speed(steps: int = 20_000, reps: int = 9) -> None:
    """plant.lanes_step alone on LANES Case II scenarios (random uncertainty), a fixed command:
    ns a step for all the lanes and a lane-step (best of ``reps``, thread CPU time)."""
    import numpy as np

    import rps_sim.fast.layout as L
    from rps_sim.config import load_sim_config
    from rps_sim.fast import plant
    from rps_sim.fast.pack import prepare

    P = np.stack([prepare(load_sim_config(ROOT / "configs" / "case2.toml",
                                          [f"sim.seed={j}", "uncertainty.mode=random"])).P
                  for j in range(plant.LANES)])
    dt = float(P[0, L.DT])
    W0 = np.zeros((plant.N_ROWS, plant.LANES))
    plant.init_lanes(P, W0, dt)  # as the kernel does, then its oscillator at t = 0
    for j in range(plant.LANES):
        W0[plant.R_OSC:plant.R_OSC + 10, j] = plant.osc_at(P[j], 0.0)
    _steps_loop()(W0.copy(), 10, dt)  # compiled outside the timing
    best = float("inf")
    for _ in range(reps):
        W = W0.copy()
        c0 = time.thread_time()
        _steps_loop()(W, steps, dt)
        best = min(best, time.thread_time() - c0)
    emit("plant", lanes=plant.LANES, steps=steps, ns_per_step=round(1e9 * best / steps, 1),
         ns_per_lane_step=round(1e9 * best / steps / plant.LANES, 1), host_probe_ms=host_probe_ms())


@functools.lru_cache(maxsize=1)
def _steps_loop():
    """A numba loop of lanes_step calls (compiled once per process)."""
    from numba import njit

    from rps_sim.fast.plant import lanes_step

    @njit
    def steps_loop(W, steps, dt):
        for k in range(steps):
            lanes_step(W, k, dt)

    return steps_loop


def diffs() -> None:
    """Per case file: the largest absolute difference between the engines, per array kind."""
    import dataclasses

    import numpy as np

    from rps_gcs.station import StationTick
    from rps_sim.config import load_sim_config
    from rps_sim.fast import run as fast_run
    from rps_sim.lockstep import run
    from rps_vehicle_emu.vehicle.vehicle import VehicleSample

    for case in CASES:
        cfg = load_sim_config(ROOT / "configs" / f"{case}.toml")
        ref, fast = run(cfg), fast_run(cfg)
        worst = {}
        for f in dataclasses.fields(StationTick):
            a, b = ref.array(f.name).astype(float), fast.array(f.name).astype(float)
            worst[f.name] = float(np.nanmax(np.abs(a - b))) if np.isfinite(a).any() else 0.0
        for f in dataclasses.fields(VehicleSample):
            worst[f"truth.{f.name}"] = float(np.max(np.abs(ref.truth_array(f.name) - fast.truth_array(f.name))))
        top = sorted(worst.items(), key=lambda kv: -kv[1])[:3]
        emit("diff", config=f"configs/{case}.toml", ticks=len(ref.ticks), largest=[[k, f"{v:.2e}"] for k, v in top])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--sizes", default="50,200,500")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeats", type=int, default=3, help="batch runs per row (best and median reported)")
    ap.add_argument("--chunk", type=int, default=None, help="scenarios per chunk (default: run_batch's)")
    ap.add_argument("--batch-only", action="store_true", help="only the batch rows")
    ap.add_argument("--skip-compile", action="store_true")
    ap.add_argument("--split", action="store_true", help="only the split of a Case II run's time")
    ap.add_argument("--diff", action="store_true", help="only the engines' largest differences per case file")
    ap.add_argument("--plant", action="store_true", help="only plant.lanes_step's time a (lane-)step")
    ap.add_argument("--scenario-cost", action="store_true",
                    help="only a batch scenario's cost on one thread (kernel per variant; prepare + kernel + metrics)")
    a = ap.parse_args()
    if a.split or a.diff or a.plant or a.scenario_cost:
        (split_speed if a.split else diffs if a.diff else plant_speed if a.plant else scenario_cost)()
        return
    if not a.batch_only:
        if not a.skip_compile:
            compile_times()
        case_speed(a.runs)
    batch_speed([int(v) for v in a.sizes.split(",")], [int(v) for v in a.threads.split(",")], a.repeats, a.chunk)


if __name__ == "__main__":
    main()
