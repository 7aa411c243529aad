"""Which engine runs a lockstep simulation: the fast numba one (sim/fast) when it covers the
config, the reference lockstep.run otherwise. Both give the same arrays (within 1e-9,
tests/sim/test_fast_engine.py)."""

from __future__ import annotations

import importlib.util

from rps_sim import lockstep
from rps_sim.config import SimConfig

ENGINES = ("auto", "fast", "reference")


def simulate(cfg: SimConfig, engine: str = "auto"):
    """(result, engine used). ``auto``: fast when ``fast.supports(cfg)`` is None; ``fast``: the fast
    engine or a ValueError with its reason; ``reference``: lockstep.run."""
    if engine not in ENGINES:
        raise ValueError(f"--engine {engine!r}: one of {', '.join(ENGINES)}")
    if engine == "reference":
        return lockstep.run(cfg), "reference"
    reason = fast_engine_missing()
    if reason is None:
        from rps_sim.fast.support import supports  # numba loads only when the fast engine may run

        reason = supports(cfg)
    if reason is None:
        from rps_sim.fast.engine import run

        return run(cfg), "fast"
    if engine == "fast":
        raise ValueError(f"--engine fast: {reason}")
    return lockstep.run(cfg), "reference"


def fast_engine_missing() -> str | None:
    """Why the fast engine cannot load here (numba is the [sim] extra), or None."""
    if importlib.util.find_spec("numba") is None:
        return "numba is not installed (pip install 'rps[sim]' gives the fast engine)"
    return None
