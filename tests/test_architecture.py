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
