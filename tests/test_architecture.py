"""The shape of the code, checked with ``ast`` (docs/architecture.md): parts small enough to
read, the ground station shippable alone, rerun in one package, no import circles, and the
package graph in docs/architecture.md current."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
MAX_CLASS_LINES = 250
MAX_FUNCTION_LINES = 60


def _modules() -> dict[str, ast.Module]:
    out = {}
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = ast.parse(path.read_text(), str(path))
    return out


MODULES = _modules()


def _type_checking_only(node: ast.AST, parents: dict) -> bool:
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            return True
    return False


def _imports(name: str, tree: ast.Module) -> set[str]:
    """Every module ``name`` imports, at any depth (a lazy import inside a function counts),
    except under ``if TYPE_CHECKING``."""
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    pkg = name if name + ".__init__" in MODULES or _is_package(name) else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)) and not _type_checking_only(node, parents):
            if isinstance(node, ast.Import):
                found |= {a.name for a in node.names}
            else:
                base = node.module or ""
                if node.level:
                    up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                found.add(base)
                found |= {f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES}
    return found


def _is_package(name: str) -> bool:
    return (SRC / Path(*name.split(".")) / "__init__.py").exists()


def test_no_class_over_250_lines_and_no_function_over_60():
    too_long = []
    for name, tree in MODULES.items():
        for node in ast.walk(tree):
            n = node.end_lineno - node.lineno + 1 if hasattr(node, "end_lineno") else 0
            if isinstance(node, ast.ClassDef) and n > MAX_CLASS_LINES:
                too_long.append(f"{name}.{node.name}: class of {n} lines")
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and n > MAX_FUNCTION_LINES:
                too_long.append(f"{name}.{node.name}: function of {n} lines")
    assert not too_long, "\n".join(too_long)


def test_the_ground_station_never_imports_the_emulator():
    offenders = {name: sorted(i for i in _imports(name, tree) if i.split(".")[0] in ("rps_vehicle_emu", "rps_sim"))
                 for name, tree in MODULES.items() if name.split(".")[0] == "rps_gcs"}
    assert not {k: v for k, v in offenders.items() if v}


def test_only_the_display_package_imports_rerun():
    users = {name for name, tree in MODULES.items() if any(i.split(".")[0] == "rerun" for i in _imports(name, tree))}
    assert users and all(name.startswith("rps_gcs.display.") for name in users), users


def test_no_import_circles():
    graph = {name: {i for i in _imports(name, tree) if i in MODULES and i != name} for name, tree in MODULES.items()}
    # a package's __init__ importing its own submodules is how packages export; not a circle
    graph = {n: {d for d in deps if not d.startswith(n + ".")} for n, deps in graph.items()}
    cycles, state = [], {}

    def visit(node, stack):
        state[node] = "open"
        stack.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == "open":
                cycles.append(" -> ".join(stack[stack.index(dep):] + [dep]))
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[node] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name, [])
    assert not cycles, "\n".join(cycles)


def test_the_architecture_page_shows_the_current_package_graph():
    from tools import architecture as arch

    assert arch.mermaid() in arch.DOC.read_text(), "run: .venv/bin/python -m tools.architecture --write"


EXTRAS_ONLY = {"numba", "dask", "distributed", "matplotlib", "pyarrow", "rps_sim"}
# pyarrow comes with rerun-sdk (a base dependency); the display reads Rerun's Arrow columns lazily
ARROW_READERS = {"rps_gcs.display.rerun_display"}


def test_the_station_and_the_emulator_run_without_the_simulator_extras():
    """pip install . (no [sim] / [campaign]) gives rps-gcs and rps-emu: neither package imports
    numba, dask, matplotlib or rps_sim, at any depth (a lazy import counts)."""
    offenders = {}
    for name, tree in MODULES.items():
        if name.split(".")[0] not in ("rps_gcs", "rps_vehicle_emu"):
            continue
        found = {i.split(".")[0] for i in _imports(name, tree)} & EXTRAS_ONLY
        if name in ARROW_READERS:
            found -= {"pyarrow"}
        if found:
            offenders[name] = sorted(found)
    assert not offenders, offenders


# ``if TYPE_CHECKING`` imports of the project's own modules, each with its reason. A type-only
# import is a dependency the import graph (and test_no_import_circles) does not see: a reader
# typed as the object it reads from, usually the process. None is left; a new one needs a reason.
TYPE_CHECKING_ALLOWED: dict[tuple[str, str], str] = {}


def _type_checking_imports(name: str, tree: ast.Module) -> set[str]:
    """The rps_* modules ``name`` imports only under ``if TYPE_CHECKING``."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for imp in ast.walk(node):
                if isinstance(imp, ast.Import):
                    found |= {a.name for a in imp.names}
                elif isinstance(imp, ast.ImportFrom):
                    found.add("." * imp.level + (imp.module or ""))
    return {i for i in found if i.startswith(".") or i.split(".")[0].startswith("rps_")}


def test_no_type_checking_imports_of_the_project_itself():
    found = {(name, imp) for name, tree in MODULES.items() for imp in _type_checking_imports(name, tree)}
    unexplained = sorted(found - set(TYPE_CHECKING_ALLOWED))
    assert not unexplained, "\n".join(f"{n}: if TYPE_CHECKING: import {i}" for n, i in unexplained)
    assert len(found) <= len(TYPE_CHECKING_ALLOWED), "an allowed TYPE_CHECKING import is gone: drop it from the list"


def _package_of(module: str) -> str:
    """rps_gcs.session.link -> rps_gcs.session; rps_gcs.process -> rps_gcs.process (a node of
    docs/architecture.md's graph)."""
    return ".".join(module.split(".")[:2])


def _package_graph(top: str) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for name, tree in MODULES.items():
        if name.split(".")[0] != top or name == top:
            continue
        me = _package_of(name)
        deps = graph.setdefault(me, set())
        deps |= {_package_of(i) for i in _imports(name, tree)
                 if i.split(".")[0] == top and i != top and _package_of(i) != me}
    return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected parts of ``graph`` with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                out.append(sorted(part))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_package_level_import_circles():
    """No two packages (or top-level modules) of one distribution import each other, however
    indirectly: a module-level acyclic graph can still tie packages into one knot (config <->
    control was one: the station's sections gather the laws' parameters, the laws built on the
    config base)."""
    for top in ("rps_gcs", "rps_vehicle_emu"):
        circles = _circles(_package_graph(top))
        assert not circles, "\n".join(" <-> ".join(c) for c in circles)


def test_the_config_base_is_a_leaf():
    """Every package declaring parameters builds on it, so it imports nothing of rps_gcs."""
    offenders = {name: sorted(i for i in _imports(name, tree)
                              if i.split(".")[0] == "rps_gcs" and not i.startswith("rps_gcs.config_base"))
                 for name, tree in MODULES.items() if name.startswith("rps_gcs.config_base")}
    assert {n for n in MODULES if n.startswith("rps_gcs.config_base")}
    assert not {k: v for k, v in offenders.items() if v}


def test_the_live_readers_read_a_snapshot_not_the_process():
    """Status is a leaf (its readers need nothing else); the status line, the HUD, the console
    and the summary read the station's snapshot and never import the process they describe."""
    status = {i for i in _imports("rps_gcs.status", MODULES["rps_gcs.status"]) if i.split(".")[0] == "rps_gcs"}
    assert not status, status
    readers = ("rps_gcs.status", "rps_gcs.summary", "rps_gcs.session.snapshot", "rps_gcs.shell.hud_feed",
               "rps_gcs.shell.console", "rps_gcs.shell.outputs", "rps_gcs.session.readiness")
    offenders = {r: "rps_gcs.process" for r in readers if "rps_gcs.process" in _imports(r, MODULES[r])}
    assert not offenders, offenders


# classes of the same name in two places of the code base, still to be given names of their own
SHARED_CLASS_NAMES = {"Endpoint", "Outputs", "Scenario", "SpeedHold", "Timing", "VehicleSection", "_Capture",
                      "_Columns"}


def test_no_two_classes_share_a_name():
    """A name says which thing it is: the station's sample (rps_gcs.station.Telemetry) is not the
    emulator's TelemetryComposer, the endpoint's counters not the emulator's, the station's
    Intake not the emulator's CommandVerdict."""
    where: dict[str, set[str]] = {}
    for name, tree in MODULES.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):
                where.setdefault(node.name, set()).add(name)
    shared = {k: sorted(v) for k, v in where.items() if len(v) > 1 and k not in SHARED_CLASS_NAMES}
    assert not shared, shared
