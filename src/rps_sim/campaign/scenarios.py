"""A spec's scenarios: the grid product times the draws, each with its own seed. Pure and
deterministic: the same spec gives the same list, on any machine, in any order of running.

Order: the grid axes as written, the first slowest (``itertools.product``), the draws innermost:
scenario ``i`` is grid point ``i // draws``, draw ``i % draws``.

Seeds: scenario ``i``'s ``numpy.random.SeedSequence`` is ``SeedSequence(spec.seed,
spawn_key=(i,))``, the ``i``-th child of ``SeedSequence(spec.seed).spawn(n)``, so one scenario's
seed does not depend on how many there are or on which ran before. Its Monte Carlo values are
drawn, axis by axis in spec order, from ``default_rng`` of that sequence's first child
(``spawn_key=(i, 0)``); its ``sim.seed`` (the run's own generator: ``uncertainty.mode =
"random"``, link loss) is the sequence's first 32-bit word, ``generate_state(1)[0]``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

from rps_sim.campaign.expr import ExprError
from rps_sim.campaign.spec import LoadedSpec, toml_value


@dataclass(frozen=True)
class Scenario:
    index: int
    seed: int  # the run's sim.seed
    values: tuple[tuple[str, Any], ...]  # every axis (helpers too) and tied key, in spec order
    overrides: tuple[str, ...]  # what load_sim_config gets: sim.seed, the fixed set, the axes, the ties
    error: str | None = None  # a tie that cannot be evaluated here (a division by zero): the row's error


def scenario_seed_sequence(spec_seed: int, index: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(spec_seed, spawn_key=(index,))


def build_scenarios(loaded: LoadedSpec) -> list[Scenario]:
    spec = loaded.spec
    grid = list(itertools.product(*(a.grid_values() for a in loaded.grid_axes)))
    out = []
    for index in range(len(grid) * spec.draws):
        point = dict(zip((a.key for a in loaded.grid_axes), grid[index // spec.draws]))
        out.append(_scenario(loaded, index, point))
    return out


def _scenario(loaded: LoadedSpec, index: int, point: dict[str, Any]) -> Scenario:
    spec = loaded.spec
    ss = scenario_seed_sequence(spec.seed, index)
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(index, 0)))
    seed = int(ss.generate_state(1)[0])
    env = {a.key: point[a.key] if a.is_grid else a.draw(rng) for a in spec.axis}
    error = None
    for key, tie in loaded.ties.items():
        try:
            env[key] = tie.evaluate(env)
        except (ExprError, ZeroDivisionError) as exc:
            env[key], error = None, f'tie."{key}": {exc}'
    config_keys = [k for k in env if "." in k and env[k] is not None]
    overrides = (f"sim.seed={seed}", *spec.set, *(f"{k}={toml_value(env[k])}" for k in config_keys))
    return Scenario(index, seed, tuple(env.items()), overrides, error)
