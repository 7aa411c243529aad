"""Campaign throughput: scenario-seconds simulated per wall second against workers and batch
size, on a LocalCluster and on a dask scheduler + workers started apart on 127.0.0.1 (the shape
of a real cluster). Prints a markdown table (docs/performance.md, "Campaigns").

    .venv/bin/python bench/campaign_throughput.py [--scenarios 16] [--duration 10] [--workers 1 2]
                                                  [--batch-sizes 1 4] [--out out/bench-campaign]

The scenarios: configs/case2.toml for --duration seconds over a grid of the uplink delay. The
throughput counts from the first task submitted to the last result (cluster start-up apart,
shown as its own column: for the separately started pair, only the client's connection). The
mean scenario wall (each run's own sim_wall_s) and the load average tell a busy machine from
a slow campaign: on a shared box two workers do not get two cores.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq

from _repo import ROOT  # the repository root, put on sys.path: tests.support
from rps_sim.campaign.run import run_campaign
from tests.support.ports import free_port
BIN = Path(sys.executable).parent


def bench_spec(directory: Path, n: int, duration_s: float) -> Path:
    spec = directory / "bench.toml"
    spec.write_text(f'name = "bench"\nbase = "{ROOT / "configs" / "case2.toml"}"\nseed = 1\n'
                    f'set = ["sim.duration_s={duration_s}"]\n[[axis]]\nkey = "link.uplink_delay_s"\n'
                    f'start = 0.1\nstop = 0.4\nnum = {n}\n')
    return spec


def start_pair(workers: int, logdir: Path) -> tuple[str, list[subprocess.Popen]]:
    """A dask scheduler and ``workers`` single-threaded workers on 127.0.0.1, ready."""
    from distributed import Client

    port = free_port("tcp")
    address = f"tcp://127.0.0.1:{port}"
    log = open(logdir / f"dask-{port}.log", "w")
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=log, stderr=subprocess.STDOUT)]
    procs.append(subprocess.Popen([str(BIN / "dask"), "worker", address, "--host", "127.0.0.1", "--nworkers",
                                   str(workers), "--nthreads", "1", "--no-dashboard"],
                                  stdout=log, stderr=subprocess.STDOUT))
    with Client(address, timeout="60s") as c:
        c.wait_for_workers(workers, timeout=120)
    return address, procs


def stop(procs: list[subprocess.Popen]) -> None:
    for p in reversed(procs):
        p.terminate()
    for p in reversed(procs):
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def measure(spec: Path, out: Path, workers: int, batch: int, scheduler: str | None) -> dict:
    s = run_campaign(spec, out, workers=workers, scheduler=scheduler, batch_size=batch,
                     progress_stream=open(os.devnull, "w"))
    assert s["scenarios_run"] == s["scenario_count"] and not s["failed_chunks"], s
    return s


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenarios", type=int, default=16)
    ap.add_argument("--duration", type=float, default=10.0, help="sim.duration_s of each scenario")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--batch-sizes", type=int, nargs="+", default=[1, 4])
    ap.add_argument("--out", default="out/bench-campaign")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    spec = bench_spec(out, a.scenarios, a.duration)
    lines = ["| cluster | workers | batch | scenarios | scenario-s | start-up [s] | run wall [s] | "
             "scenario-s per wall s | mean scenario wall [s] | load (1 min) after |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    load = os.getloadavg()[0]
    for workers in a.workers:
        for where in ("LocalCluster", "scheduler + worker"):
            address, procs = start_pair(workers, out) if where != "LocalCluster" else (None, [])
            try:
                for batch in a.batch_sizes:
                    run_dir = out / f"{'local' if address is None else 'pair'}-w{workers}-b{batch}-{time.time_ns()}"
                    s = measure(spec, run_dir, workers, batch, address)
                    walls = pq.read_table(run_dir / "results.parquet").column("sim_wall_s").to_pylist()
                    lines.append(f"| {where} | {s['workers']} | {batch} | {s['scenario_count']} | "
                                 f"{s['scenario_seconds_simulated']:.0f} | {s['startup_s']:.1f} | "
                                 f"{s['run_wall_s']:.1f} | {s['throughput_scenario_s_per_wall_s']:.1f} | "
                                 f"{sum(walls) / len(walls):.2f} | {os.getloadavg()[0]:.1f} |")
                    print(lines[-1], flush=True)
            finally:
                stop(procs)
    cmd = "python bench/campaign_throughput.py " + " ".join(sys.argv[1:])
    report = (f"`{cmd.strip()}` ({os.cpu_count()} cores, load average {load:.1f} at the start; engine: "
              f"{s['engine']}; dask {s['versions']['distributed']})\n\n" + "\n".join(lines) + "\n")
    (out / "campaign_throughput.md").write_text(report)
    print("\n" + report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
