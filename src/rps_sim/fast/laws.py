"""The station's laws as the fast engine runs them: the very step functions of rps_gcs (written
once, arithmetic only), compiled by numba, their gains and state loaded from and stored into the
kernel's vectors by layout.py's blocks.

numba compiles a call only to a compiled callee: the helpers a step calls (HELPERS) are registered
so that numba compiles each call to one as that function's own body. A law that calls a
function missing here fails to compile, loudly; a field added to a law's gains NamedTuple is
carried by the generated loaders without an edit here.
"""

from __future__ import annotations

import inspect
import typing

from numba import njit
from numba.extending import overload

from rps_gcs.control import aims, direct, dsmc, lqr, spasm, windup
from rps_gcs.pilot import model as pilot_model
from rps_gcs.pilot import reference
from rps_gcs.prediction import history, implicit, linear_model, smith
from rps_sim.fast import layout as L

HELPERS = (windup.pushes_past_limit, spasm.project, spasm.tanh, linear_model.linear_step, implicit.brent_step)
# the source files of the laws compiled here (jit_cache: the kernel's cache depends on them)
LAW_MODULES = (windup, spasm, dsmc, lqr, direct, reference, linear_model, smith, history, aims, pilot_model,
               implicit)


_COMPILED: set = set()


def compile_calls_to(fn) -> None:
    """numba compiles a call to the plain function ``fn`` (from a compiled function) as ``fn``
    itself; once per function."""
    if fn in _COMPILED:
        return
    _COMPILED.add(fn)
    ns = {"fn": fn}
    exec(f"def typer({', '.join(inspect.signature(fn).parameters)}):\n    return fn\n", ns)
    ns["typer"].__signature__ = inspect.signature(fn)  # numba compares the two, annotations included
    overload(fn)(ns["typer"])  # compiled on its own and inlined by LLVM (numba's IR inlining warns here)


for _fn in HELPERS:
    compile_calls_to(_fn)

spasm_step = njit(inline="always")(spasm.spasm_step)
dsmc_step = njit(inline="always")(dsmc.dsmc_step)
lqr_step = njit(inline="always")(lqr.lqr_step)
direct_step = njit(inline="always")(direct.direct_step)
profile_command = njit(inline="always")(reference.profile_command)
prefilter_accel = njit(inline="always")(reference.prefilter_accel)
linear_step = njit(inline="always")(linear_model.linear_step)
smith_step = njit(inline="always")(smith.smith_step)
aims_record = njit(inline="always")(aims.aims_record)
aims_at = njit(inline="always")(aims.aims_at)
crossover_step = njit(inline="always")(pilot_model.crossover_step)
pilot_error = njit(inline="always")(pilot_model.pilot_error)
fixed_point_start = njit(inline="always")(implicit.fixed_point_start)
fixed_point_next = njit(inline="always")(implicit.fixed_point_next)


def _nested(nt: type, start: int, ns: dict, counter: list[int]) -> str:
    hints = typing.get_type_hints(nt)
    ns[nt.__name__] = nt
    args = []
    for f in nt._fields:
        if L.is_namedtuple(hints[f]):
            args.append(_nested(hints[f], start, ns, counter))
        else:
            args.append(f"V[{start + counter[0]}]")
            counter[0] += 1
    return f"{nt.__name__}({', '.join(args)})"


def loader(nt: type, start: int):
    """A compiled V -> nt(V[start], V[start + 1], ...) (nested NamedTuples in field order)."""
    ns: dict = {}
    src = f"def load(V):\n    return {_nested(nt, start, ns, [0])}\n"
    exec(compile(src, f"<load {nt.__name__} at {start}>", "exec"), ns)
    return njit(inline="always")(ns["load"])


def storer(nt: type, start: int):
    """A compiled (V, value) -> None writing a flat NamedTuple of floats into V[start...]."""
    n = len(nt._fields)
    body = "\n".join(f"    V[{start + i}] = x[{i}]" for i in range(n)) or "    pass"
    ns: dict = {}
    exec(compile(f"def store(V, x):\n{body}\n", f"<store {nt.__name__} at {start}>", "exec"), ns)
    return njit(inline="always")(ns["store"])


def flatten(value) -> list[float]:
    """A (nested) NamedTuple of floats as the flat list its block holds."""
    out: list[float] = []
    for v in value:
        out.extend(flatten(v) if isinstance(v, tuple) else [float(v)])
    return out


# load_<block>(P) for every block of the parameter layout (gains), load_<block>_state(S) and
# store_<block>_state(S, state) for every block of the station state, load_link_<block>(row) for
# every block of a measured link's row: generated, as the layout is
globals().update({f"load_{name}": loader(nt, start) for name, (start, nt) in L.PARAMS.blocks.items()})
globals().update({f"load_{name}_state": loader(nt, start) for name, (start, nt) in L.STATE.blocks.items()})
globals().update({f"load_link_{name}": loader(nt, start) for name, (start, nt) in L.LINK.blocks.items()})
globals().update({f"store_{name}_state": storer(nt, start) for name, (start, nt) in L.STATE.blocks.items()})
