"""Where a chunk of scenarios is simulated: the one seam between a campaign and a simulator.

``run_batch(cfgs) -> list[metrics dict]`` is the engine: the fast numba batch
(``rps_sim.fast.run_batch``, the same metrics within 1e-9, tests/sim/test_fast_engine.py),
which runs the scenarios it does not cover (JSBSim, measured horizon, ...) on the reference loop.
``reference_batch`` is the reference loop alone (``lockstep.run`` + ``metrics.compute``).

The configs are built on the client (``prepare``), so the workers need the installed package
only, not the case files at the same path; a scenario whose config is refused (a normal draw
out of range) arrives here as its error text.

The fast batch runs chunks on a pool of threads; under Dask's worker processes it runs one
thread per worker (N workers x N threads on N cores would oversubscribe every core).
"""

from __future__ import annotations

from typing import Any

from rps_gcs.config import ConfigError
from rps_sim.campaign.scenarios import Scenario
from rps_sim.config import SimConfig, load_sim_config

ERROR_TEXT_MAX = 2000

Item = tuple[int, SimConfig | None, str | None]  # (scenario index, its config, or why there is none)


def reference_batch(cfgs: list[SimConfig]) -> list[dict[str, Any]]:
    """The reference engine: the lockstep loop, one scenario after the other."""
    from rps_sim.lockstep import run
    from rps_sim.metrics import compute

    return [compute(run(cfg)) for cfg in cfgs]


def fast_batch(cfgs: list[SimConfig]) -> list[dict[str, Any]]:
    """The fast engine, one thread (a Dask worker process is the unit of parallelism)."""
    from rps_sim.fast import run_batch as fast_run_batch  # numba loads in the worker

    return fast_run_batch(cfgs, threads=1)


run_batch = fast_batch  # the seam


def prepare(base: str, scenarios: list[Scenario]) -> list[Item]:
    """Each scenario's SimConfig from the base case and its overrides, or its error text."""
    out: list[Item] = []
    for s in scenarios:
        if s.error is not None:
            out.append((s.index, None, s.error))
            continue
        try:
            out.append((s.index, load_sim_config(base, list(s.overrides)), None))
        except ConfigError as exc:
            out.append((s.index, None, f"config: {exc.key}: {exc.reason}"))
    return out


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"[:ERROR_TEXT_MAX]


def run_chunk(items: list[Item]) -> list[dict[str, Any]]:
    """Simulate a chunk; one outcome per item: ``{"scenario", "metrics" (None on error), "error"}``.

    A scenario that raises is an outcome with its error, never a failed chunk: when the batch
    raises, its scenarios are run one by one to find the ones that do."""
    outcomes = {i: {"scenario": i, "metrics": None, "error": err} for i, cfg, err in items if cfg is None}
    ok = [(i, cfg) for i, cfg, _ in items if cfg is not None]
    try:
        pairs = list(zip(ok, run_batch([cfg for _, cfg in ok]), strict=True))
    except Exception:  # noqa: BLE001 - isolate the scenario that raised
        pairs = []
        for i, cfg in ok:
            try:
                pairs.append(((i, cfg), run_batch([cfg])[0]))
            except Exception as exc:  # noqa: BLE001 - a scenario's failure is its row, not the campaign's
                outcomes[i] = {"scenario": i, "metrics": None, "error": _error_text(exc)}
    for (i, _), metrics in pairs:
        outcomes[i] = {"scenario": i, "metrics": metrics, "error": None}
    return [outcomes[i] for i, _, _ in items]
