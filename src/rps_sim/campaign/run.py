"""The campaign's shell: the Dask cluster, the chunks, the progress line and the files.

Chunks of ``batch_size`` scenarios are Dask tasks (``chunks.run_chunk``); each finished chunk is
a Parquet part at once (table.py), so a killed campaign loses only the chunks in flight and the
same command resumes it. DIR/spec.json pins the directory to one spec (its hash): another spec's
results are refused, not mixed.
"""

from __future__ import annotations

import contextlib
import json
import logging
import platform
import sys
import time
import traceback
import uuid
from collections import Counter
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Iterator

from rps_gcs.safe_files import write_atomic
from rps_sim.campaign import chunks
from rps_sim.campaign.progress import CampaignProgress
from rps_sim.campaign.scenarios import Scenario, build_scenarios
from rps_sim.campaign.spec import LoadedSpec, load_spec
from rps_sim.campaign.table import combine, finished, row, set_aside_damaged, write_part, write_results

VERSIONED = ("rps", "numpy", "scipy", "dask", "distributed", "pyarrow")


class CancelRaceFilter(logging.Filter):
    """Drops the one record distributed's ``sync`` leaves when Ctrl-C lands before its coroutine
    has started: the ``cancel`` callback reads a ``future`` not yet assigned, and tornado logs the
    NameError with its traceback after our own "interrupted" line. Nothing else is dropped."""

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        if not isinstance(exc, NameError) or "'future'" not in str(exc):
            return True
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        return not (last and last[0].name == "cancel"
                    and Path(last[0].filename).parts[-2:] == ("distributed", "utils.py"))


def quiet_the_cancel_race() -> None:
    """Install CancelRaceFilter on tornado's callback logger, once."""
    log = logging.getLogger("tornado.application")
    if not any(isinstance(f, CancelRaceFilter) for f in log.filters):
        log.addFilter(CancelRaceFilter())


WORKER_WAIT_S = 60.0
CONNECT_WAIT_S = 10.0  # a scheduler on a reachable machine answers in well under a second


class CampaignDirError(ValueError):
    """--out holds another spec's results."""


class CampaignClusterError(ValueError):
    """--scheduler cannot be reached, or has no worker."""


def claim_dir(out: Path, loaded: LoadedSpec) -> None:
    """Write DIR/spec.json, or check that the one there is this spec's."""
    pin = out / "spec.json"
    if pin.exists():
        held = json.loads(pin.read_text()).get("spec_hash")
        if held != loaded.spec_hash:
            raise CampaignDirError(f"--out {out}: holds the results of another spec (spec.json: {held}; "
                                   f"{loaded.path}: {loaded.spec_hash}); give another --out or remove it")
        return
    if (out / "parts").is_dir() and any((out / "parts").iterdir()):
        raise CampaignDirError(f"--out {out}: has parts/ but no spec.json; give another --out or remove it")
    write_atomic(pin, json.dumps({"spec_hash": loaded.spec_hash, "spec_file": str(loaded.path),
                               "spec": loaded.normalised()}, indent=2) + "\n")


@contextlib.contextmanager
def open_client(client=None, scheduler: str | None = None, workers: int = 2,
                connect_timeout_s: float = CONNECT_WAIT_S) -> Iterator[tuple[Any, str]]:
    """(a distributed.Client, where it runs): the given client, the scheduler at ``scheduler``
    (given ``connect_timeout_s`` to answer, said on stderr first), or a LocalCluster of
    ``workers`` single-threaded processes on 127.0.0.1."""
    if client is not None:
        yield client, str(client.scheduler.address)
        return
    from distributed import Client, LocalCluster

    if scheduler:
        with _connect(Client, scheduler, connect_timeout_s) as c:
            if not c.scheduler_info()["workers"]:
                print(f"rps-sim campaign: connected to {scheduler}; waiting up to {WORKER_WAIT_S:g} s for a worker",
                      file=sys.stderr, flush=True)
            try:
                c.wait_for_workers(1, timeout=WORKER_WAIT_S)
            except TimeoutError:
                raise CampaignClusterError(f"--scheduler {scheduler}: no worker joined within "
                                           f"{WORKER_WAIT_S:g} s (start one: dask worker {scheduler})") from None
            yield c, scheduler
        return
    # The documented shape: the client closes before its cluster. Why the workers' exit needed
    # worker_setup.dask_teardown: docs/campaigns.md, Closing the local cluster.
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=logging.WARNING,
                      preload=["rps_sim.campaign.worker_setup"]) as cluster, Client(cluster) as c:
        yield c, "LocalCluster"


def _connect(client_cls, scheduler: str, timeout_s: float):
    """A Client of the scheduler at ``scheduler``, or CampaignClusterError within ``timeout_s``."""
    print(f"rps-sim campaign: connecting to {scheduler} (timeout {timeout_s:g} s, --connect-timeout)",
          file=sys.stderr, flush=True)
    try:
        return client_cls(scheduler, timeout=f"{timeout_s:g}s")
    except (OSError, TimeoutError, ValueError) as exc:  # refused, unreachable, a malformed address
        raise CampaignClusterError(f"--scheduler {scheduler}: cannot connect within {timeout_s:g} s "
                                   f"({type(exc).__name__}: {exc})") from None


def _submit(client, loaded: LoadedSpec, todo: list[Scenario], batch_size: int) -> dict:
    tag = uuid.uuid4().hex[:8]
    futures = {}
    for k in range(0, len(todo), batch_size):
        chunk = todo[k:k + batch_size]
        items = chunks.prepare(str(loaded.base_path), chunk)
        futures[client.submit(chunks.run_chunk, items, pure=False, key=f"rps-campaign-{tag}-{chunk[0].index}")] = chunk
    return futures


def _execute(client, loaded: LoadedSpec, todo: list[Scenario], batch_size: int, parts: Path,
             progress: CampaignProgress) -> dict[str, Any]:
    """Run the chunks; each finished one becomes a part. Returns what ran (counts, seconds)."""
    from distributed import as_completed

    futures = _submit(client, loaded, todo, batch_size)
    by_index = {s.index: s for s in todo}
    ran, sim_s, failed = 0, 0.0, []
    t0 = time.perf_counter()
    try:
        for fut in as_completed(list(futures)):
            try:
                outcomes = fut.result()
            except Exception as exc:  # noqa: BLE001 - the cluster lost the chunk (a worker died): not persisted
                failed.append(f"scenarios {futures[fut][0].index}..{futures[fut][-1].index}: "
                              f"{type(exc).__name__}: {exc}")
                continue
            rows = [row(by_index[o["scenario"]], o) for o in outcomes]
            write_part(parts, rows)
            ran += len(rows)
            sim_s += sum(o["metrics"]["duration_s"] for o in outcomes if o["metrics"] is not None)
            progress.advance(len(rows))
    finally:
        client.cancel(list(futures))  # an interrupt: nothing keeps running for a campaign that is gone
    return {"ran": ran, "sim_s": sim_s, "run_wall_s": time.perf_counter() - t0, "failed_chunks": failed}


def _versions() -> dict[str, str | None]:
    out = {}
    for name in VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def table_meta(loaded: LoadedSpec) -> dict[str, Any]:
    """What plot.py needs to know of the spec, stored in results.parquet's schema."""
    s = loaded.spec
    return {"name": s.name, "draws": s.draws, "ties": list(loaded.ties), "plot": s.plot.model_dump(),
            "axes": [{"key": a.key, "kind": "grid" if a.is_grid else "monte_carlo",
                      "config_key": a.is_config_key} for a in s.axis]}


TASKS_PER_WORKER = 8  # enough tasks that the workers finish together
BATCH_QUANTUM = 8  # the fast engine steps this many scenarios at once (fast.lanes.LANES)
BATCH_MAX = 200


def auto_batch_size(n_todo: int, n_workers: int) -> int:
    """Scenarios per Dask task when none is given: the scenarios over TASKS_PER_WORKER tasks a
    worker, in whole lane groups, within [BATCH_QUANTUM, BATCH_MAX]. Small tasks pay the
    scheduling and transfer per task (10 a task missed the Case II Monte Carlo's rate), a few
    large ones leave a worker idle at the end."""
    per_task = -(-max(n_todo, 1) // (TASKS_PER_WORKER * max(n_workers, 1)))
    lanes = -(-per_task // BATCH_QUANTUM) * BATCH_QUANTUM
    return min(max(lanes, BATCH_QUANTUM), BATCH_MAX)


def run_campaign(spec_path: str | Path, out: str | Path, workers: int = 2, scheduler: str | None = None,
                 batch_size: int | None = None, client=None, progress_stream=None,
                 extra_set: list[str] = (), connect_timeout_s: float | None = None) -> dict[str, Any]:
    """Run (or resume) a campaign; writes DIR/parts/, DIR/results.parquet, DIR/campaign.json
    and returns campaign.json's content. ``extra_set``: overrides added to the spec's ``set``;
    ``batch_size``: scenarios per Dask task, None: auto_batch_size for the cluster's workers;
    ``connect_timeout_s``: how long a ``scheduler`` has to answer, None: CONNECT_WAIT_S."""
    t0 = time.perf_counter()
    quiet_the_cancel_race()
    loaded = load_spec(spec_path, list(extra_set))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    claim_dir(out, loaded)
    scenarios = build_scenarios(loaded)
    for aside in set_aside_damaged(out / "parts"):  # its scenarios run again below
        print(f"rps-sim campaign: {aside.with_suffix('')}: damaged (not a readable Parquet file); "
              f"moved aside to {aside.name}, its scenarios run again", file=sys.stderr)
    done = finished(out / "parts")
    todo = [s for s in scenarios if s.index not in done]
    ran, where, n_workers, started = {"ran": 0, "sim_s": 0.0, "run_wall_s": 0.0, "failed_chunks": []}, None, 0, t0
    if todo:  # everything done already: no cluster is started
        with open_client(client, scheduler, workers, connect_timeout_s or CONNECT_WAIT_S) as (c, where):
            n_workers = len(c.scheduler_info()["workers"])
            batch_size = batch_size or auto_batch_size(len(todo), n_workers)
            started = time.perf_counter()
            with CampaignProgress(len(scenarios), len(scenarios) - len(todo), progress_stream,
                                  label=loaded.spec.name or loaded.path.stem) as progress:
                ran = _execute(c, loaded, todo, batch_size, out / "parts", progress)
    cols = ["scenario", "seed", *(a.key for a in loaded.spec.axis), *loaded.ties, "status", "error"]
    table = combine(out / "parts", cols)
    write_results(table, out / "results.parquet", table_meta(loaded))
    summary = _summary(loaded, len(scenarios), len(scenarios) - len(todo), ran, table, where, n_workers, batch_size)
    summary |= {"startup_s": started - t0, "wall_s": time.perf_counter() - t0}
    write_atomic(out / "campaign.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _summary(loaded: LoadedSpec, n: int, resumed: int, ran: dict[str, Any], table, where: str, n_workers: int,
             batch_size: int | None) -> dict[str, Any]:
    statuses = Counter(table.column("status").to_pylist()) if table.num_rows else Counter()
    run_wall = ran["run_wall_s"]
    return {
        "spec_file": str(loaded.path.resolve()), "spec": loaded.normalised(), "spec_hash": loaded.spec_hash,
        "base": str(loaded.base_path), "versions": _versions(), "python": platform.python_version(),
        "engine": f"{chunks.run_batch.__module__}.{chunks.run_batch.__name__}",
        "scenario_count": n, "scenarios_in_table": table.num_rows, "scenarios_run": ran["ran"],
        "scenarios_resumed": resumed, "failed_chunks": ran["failed_chunks"], "statuses": dict(sorted(statuses.items())),
        "scenario_seconds_simulated": ran["sim_s"], "run_wall_s": run_wall,
        "throughput_scenario_s_per_wall_s": ran["sim_s"] / run_wall if run_wall > 0 else None,
        "workers": n_workers, "scheduler": where, "batch_size": batch_size,
        "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
