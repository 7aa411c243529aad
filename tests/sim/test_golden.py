"""The golden lockstep outputs (tests/sim/golden, written by golden_cases.py from the reference
engine): every case file by every variant, re-run on the reference engine and on the engine
``auto`` picks, equal within the engines' stated tolerance (rps_sim.simulation: 1e-9)."""

from __future__ import annotations

import numpy as np
import pytest

from rps_sim import lockstep
from rps_sim.simulation import simulate
import golden_cases as G

TOL = 1e-9
RUNS = G.runs()


def _golden(case: str, variant: str) -> dict[str, np.ndarray]:
    with np.load(G.GOLDEN_DIR / f"{case}.npz") as z:
        return {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith(variant + "/")}


def _assert_equal(want: dict[str, np.ndarray], got: dict[str, np.ndarray], what: str) -> None:
    assert want.keys() == got.keys(), what
    for name, a in want.items():
        b = got[name]
        assert a.shape == b.shape, f"{what} {name}: {b.shape} rows, golden {a.shape}"
        assert np.array_equal(np.isnan(a), np.isnan(b)), f"{what} {name}: NaN where the golden has none"
        ok = ~np.isnan(a)
        err = np.max(np.abs(a[ok] - b[ok]), initial=0.0)
        assert err <= TOL, f"{what} {name}: {err:.3g} from the golden"


def test_every_case_file_has_its_golden_runs():
    cases = {c for c, _, _ in RUNS}
    assert {p.stem for p in G.GOLDEN_DIR.glob("*.npz")} == cases
    for case in cases:
        with np.load(G.GOLDEN_DIR / f"{case}.npz") as z:
            variants = {k.split("/", 1)[0] for k in z.files}
        assert variants == {v for c, v, _ in RUNS if c == case}, case


@pytest.mark.parametrize("case,variant,sets", RUNS, ids=[f"{c}-{v}" for c, v, _ in RUNS])
def test_the_reference_engine_reproduces_the_golden_run(case, variant, sets):
    _assert_equal(_golden(case, variant), G.signals(lockstep.run(G.config(case, sets))), f"{case}/{variant}")


@pytest.mark.parametrize("case,variant,sets", RUNS, ids=[f"{c}-{v}" for c, v, _ in RUNS])
def test_the_engine_auto_picks_reproduces_the_golden_run(case, variant, sets):
    result, _engine = simulate(G.config(case, sets), "auto")
    _assert_equal(_golden(case, variant), G.signals(result), f"{case}/{variant}")
