"""Every config field a station law reads reaches the fast engine's kernel.

For each field of the laws' config models (iterated from ``model_fields``: a field added later is
tested without an edit here) the test perturbs it from its default on a short Case II and asserts
that the run changed (the field is read) and that the fast engine equals the reference engine
(so the kernel reads it too). A field the fast engine refuses must say so in ``supports()``.

Then the laws' gains: each ``*Gains.of`` (and a law's initial state) reads every field of its
Params, and a gains NamedTuple grown by a field is carried into a compiled kernel by the generated
layout and loaders alone, end to end, with no edit to the engine.
"""

from __future__ import annotations

import ast
import math
import typing
from pathlib import Path
from typing import Literal, NamedTuple, get_args, get_origin

import numpy as np
import pytest
from numba import njit
from pydantic import ValidationError

from rps_gcs.config import ConfigError
from rps_gcs.config.model import ConfigModel
from rps_gcs.config.schema import ControllerConfig, PredictorConfig, ReferenceConfig
from rps_gcs.control.dsmc import DsmcGains, DsmcParams, DsmcState, dsmc_step
from rps_gcs.control.lqr import LqrGains, LqrParams
from rps_gcs.control.spasm import SpasmGains, SpasmParams, SpasmState
from rps_gcs.pilot.model import PilotGains, PilotModelParams, equalisation
from rps_gcs.pilot.reference import Prefilter, PrefilterParams, ProfileGains, ProfileParams
from rps_gcs.prediction.linear_model import LinearModel
from rps_sim import lockstep
from rps_sim.config import PilotSection, load_sim_config
from rps_sim.fast import laws, layout, run, supports

TOL = 1e-9
SHORT = ("sim.duration_s=3",)
# the runs a section's fields are tried on (a field need change only one of them)
BASES: dict[str, tuple[tuple[str, ...], ...]] = {
    "controller.spasm": ((), ("controller.spasm.surface=reference_load",), ("controller.spasm.gamma_adapt=50",)),
    "controller.dsmc": (("controller.kind=dsmc",), ("controller.kind=dsmc", "controller.dsmc.eta=1.0")),
    "controller.lqr": (("controller.kind=lqr",),),
    "controller": ((), ("controller.kind=direct",), ("controller.kind=lqr", "controller.n_yc_max_g=2.5"),
                   ("reference.profile.amplitude_rad=-0.35", "controller.kind=lqr")),
    "reference.profile": (("reference.profile.start_s=0.5",),
                          ("reference.profile.kind=doublet", "reference.profile.start_s=0.5",
                           "reference.profile.width_s=1.0"),
                          ("reference.profile.kind=sweep", "reference.profile.start_s=0.5",
                           "reference.profile.sweep_duration_s=2.0", "reference.profile.sweep_f0_hz=0.3",
                           "reference.profile.sweep_f1_hz=1.0", "reference.profile.amplitude_rad=0.2")),
    "reference.prefilter": ((),),
    "reference": ((),),
    "predictor": ((), ("predictor.kind=paper",)),
    "pilot.model": (("pilot.source=model", "controller.kind=direct"),
                    ("pilot.source=model", "pilot.model.lag_s=0.1", "pilot.model.crossover_radps=0.25"),
                    ("pilot.source=model", "controller.kind=direct", "pilot.model.output_limit=1.0")),  # at the limit
    "pilot": ((),),
}
MODELS: dict[str, type[ConfigModel]] = {
    "controller.spasm": SpasmParams, "controller.dsmc": DsmcParams, "controller.lqr": LqrParams,
    "controller": ControllerConfig, "reference.profile": ProfileParams, "reference.prefilter": PrefilterParams,
    "reference": ReferenceConfig, "predictor": PredictorConfig, "pilot.model": PilotModelParams, "pilot": PilotSection,
}
# fields a law does not read on the fast path, each with the word supports() names it by (refused),
# or why it does not move a known-horizon simulation (not read there)
REFUSED: dict[str, str] = {}
NOT_READ = {
    "predictor.uplink_delay_s": "the simulation's assumed delays: covered by the golden runs, None by default",
    "predictor.downlink_delay_s": "as uplink_delay_s",
    "predictor.max_horizon_s": "bounds the measured horizon only",
    "controller.lqr": "a sub-model: its own section", "controller.spasm": "a sub-model",
    "controller.dsmc": "a sub-model",
    "reference.profile": "a sub-model", "reference.prefilter": "a sub-model", "pilot.model": "a sub-model",
}


def _scalar_fields() -> list[tuple[str, str]]:
    return [(section, name) for section, model in MODELS.items() for name in model.model_fields
            if f"{section}.{name}" not in NOT_READ]


def _candidates(section: str, name: str) -> list[str]:
    """Values to try for the field, in order: another literal, or the default moved both ways."""
    info = MODELS[section].model_fields[name]
    if get_origin(info.annotation) is Literal:
        return [str(v) for v in get_args(info.annotation) if v != info.default]
    d = float(info.default)
    return [repr(v) for v in (d * 1.3, d * 0.7, d + 0.3, d - 0.3, d * 2.0, d + 1.0) if v != d and math.isfinite(v)]


def _u(result) -> np.ndarray:
    return np.asarray(result.array("u_g"), dtype=float)


_REF_CACHE: dict[tuple[str, ...], np.ndarray] = {}


def _reference_u(sets: tuple[str, ...]) -> np.ndarray:
    if sets not in _REF_CACHE:
        _REF_CACHE[sets] = _u(lockstep.run(load_sim_config("configs/case2.toml", list(SHORT + sets))))
    return _REF_CACHE[sets]


def _same(ref, fast) -> float:
    err = 0.0
    for n in layout.TICK_FIELDS:
        a, b = np.asarray(ref.array(n), dtype=float), np.asarray(fast.array(n), dtype=float)
        assert np.array_equal(np.isnan(a), np.isnan(b)), n
        assert np.array_equal(a[np.isinf(a)], b[np.isinf(a)]), n  # sample_age_s before any sample
        ok = np.isfinite(a)
        err = max(err, float(np.max(np.abs(a[ok] - b[ok]), initial=0.0)))
    return err


@pytest.mark.parametrize("section,name", _scalar_fields(), ids=[f"{s}.{n}" for s, n in _scalar_fields()])
def test_a_perturbed_field_moves_both_engines_alike(section, name):
    key = f"{section}.{name}"
    moved = []
    for base in BASES[section]:
        for value in _candidates(section, name):
            try:
                cfg = load_sim_config("configs/case2.toml", list(SHORT + base + (f"{key}={value}",)))
            except (ConfigError, ValidationError, ValueError):
                continue
            reason = supports(cfg)
            if reason is not None:
                assert key in REFUSED and REFUSED[key] in reason, f"{key}={value}: fast engine refuses: {reason}"
                return
            ref = lockstep.run(cfg)
            if len(_u(ref)) == len(_reference_u(base)) and np.max(np.abs(_u(ref) - _reference_u(base))) < 1e-12:
                continue  # this value does not move this run: try another
            assert _same(ref, run(cfg)) <= TOL, f"{key}={value} on {base}: the fast engine differs"
            moved.append((base, value))
            break
        if moved:
            break
    assert key not in REFUSED, f"{key}: listed as refused but the fast engine ran it"
    assert moved, f"{key}: no value tried moved the run (is the field read?)"


def test_every_section_of_the_laws_is_tried():
    assert set(BASES) == set(MODELS)
    for key in REFUSED:
        section, _, name = key.rpartition(".")
        assert name in MODELS[section].model_fields, key


MODEL = LinearModel.paper(246.0, 0.28, 0.05)
LAW_INPUTS: dict[type[ConfigModel], typing.Callable] = {
    SpasmParams: lambda p: (SpasmGains.of(p, MODEL, -3.0, 7.0), SpasmState.initial(p)),
    DsmcParams: lambda p: DsmcGains.of(p, MODEL, -3.0, 7.0),
    LqrParams: lambda p: LqrGains.of(p, MODEL),
    ProfileParams: ProfileGains.of,
    PrefilterParams: lambda p: Prefilter(p, 0.02).gains,
    PilotModelParams: lambda p: (PilotGains.of(p, equalisation(p, "n_yc", 246.0, 0.28, 0.928), 0.02),
                                 PilotGains.of(p, equalisation(p, "gamma", 246.0, 0.28, 0.928), 0.02)),
}


@pytest.mark.parametrize("params", list(LAW_INPUTS), ids=lambda t: t.__name__)
def test_each_gains_of_reads_every_field_of_its_params(params):
    """A field of a law's Params that its gains (or initial state) do not carry would never reach
    the step function: each one, moved, moves them."""
    base = LAW_INPUTS[params](params())
    for name, info in params.model_fields.items():
        moved = False
        for value in _candidates_of(info):
            try:
                p = params(**{name: value})
            except ValidationError:
                continue
            if LAW_INPUTS[params](p) != base:
                moved = True
                break
        assert moved, f"{params.__name__}.{name}: not carried into its gains"


def _candidates_of(info) -> list:
    if get_origin(info.annotation) is Literal:
        return [v for v in get_args(info.annotation) if v != info.default]
    d = float(info.default)
    return [d * 1.3, d * 0.7, d + 0.3, d - 0.3, d + 0.05]


def test_the_layout_holds_each_laws_gains_in_its_field_order():
    for slots in (layout.PARAMS, layout.STATE):
        spans = sorted((start, start + layout.flat_size(nt)) for start, nt in slots.blocks.values())
        assert all(a[1] <= b[0] for a, b in zip(spans, spans[1:]))
        assert spans[-1][1] <= slots.n
    assert layout.PARAMS.blocks["dsmc"][1] is DsmcGains and layout.N_PARAMS == layout.PARAMS.n


class _GrownGains(NamedTuple):
    """DsmcGains with one field more: a law given a new parameter."""

    base: DsmcGains
    bias_g: float


def _grown_step(g: _GrownGains, st: DsmcState, theta_hat: float, n_y_hat: float, theta_c: float, theta_c_dot: float,
                theta_c_ddot: float, dt_s: float) -> tuple[float, float, DsmcState]:
    u, s, nxt = dsmc_step(g.base, st, theta_hat, n_y_hat, theta_c, theta_c_dot, theta_c_ddot, dt_s)
    return u + g.bias_g, s, nxt


def test_a_new_law_parameter_reaches_a_compiled_kernel_through_the_generated_layout():
    """End to end: a law whose gains grew a field is packed by laws.flatten into a block of a
    Slots layout and loaded by laws.loader in a compiled kernel; the kernel's command equals the
    Python step's and moves with the new field. Nothing else is written for the new field."""
    slots = layout.Slots()
    slots.names("SOMETHING_BEFORE")
    start = slots.block("grown", _GrownGains)
    load = laws.loader(_GrownGains, start)
    laws.compile_calls_to(dsmc_step)
    step = njit(_grown_step)

    @njit
    def kernel(P, th):
        u, s, _ = step(load(P), DsmcState(0.0), th, 0.1, 0.2, 0.0, 0.0, 0.02)
        return u

    got = []
    for bias in (0.0, 0.7):
        g = _GrownGains(DsmcGains.of(DsmcParams(), MODEL, -3.0, 7.0), bias)
        P = np.zeros(slots.n)
        P[start:start + layout.flat_size(_GrownGains)] = laws.flatten(g)
        want = _grown_step(g, DsmcState(0.0), 0.15, 0.1, 0.2, 0.0, 0.0, 0.02)[0]
        assert kernel(P, 0.15) == pytest.approx(want, abs=1e-12)
        got.append(kernel(P, 0.15))
    assert got[1] - got[0] == pytest.approx(0.7)


SRC = Path(__file__).resolve().parents[2] / "src"
NAMEDTUPLE_API = {"_replace", "_fields", "_asdict", "_make"}


def test_the_simulator_reads_no_private_attribute_of_another_object():
    """rps_sim reads what rps_gcs and the emulator expose: no ``obj._name`` but its own (self, cls)."""
    found = []
    for path in sorted((SRC / "rps_sim").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                    and node.attr not in NAMEDTUPLE_API
                    and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
                found.append(f"{path.relative_to(SRC)}:{node.lineno}: {ast.unparse(node)}")
    assert not found, "\n".join(found)


def test_the_kernels_laws_are_rps_gcs_functions_compiled():
    """Each compiled law in fast.laws wraps a function of an rps_gcs module (the one the Python
    classes call); fast/ itself defines no law arithmetic under a law's name."""
    compiled = {n: getattr(laws, n) for n in ("spasm_step", "dsmc_step", "lqr_step", "direct_step", "profile_command",
                                              "prefilter_accel", "linear_step", "crossover_step", "pilot_error")}
    for name, dispatcher in compiled.items():
        assert dispatcher.py_func.__module__.startswith("rps_gcs."), name
        assert dispatcher.py_func.__name__ == name
    kernel_defs = {node.name for path in (SRC / "rps_sim" / "fast").glob("*.py") if path.name != "laws.py"
                   for node in ast.walk(ast.parse(path.read_text())) if isinstance(node, ast.FunctionDef)}
    assert not kernel_defs & (set(compiled) | {"spasm", "dsmc", "lqr", "tanh", "raw_command"})
