"""The package graph of src/ as Mermaid (docs/architecture.md embeds it; a test keeps it current).

    .venv/bin/python -m tools.architecture            # print the graph
    .venv/bin/python -m tools.architecture --write    # rewrite the block in docs/architecture.md

A node is a package (or a top-level module) of rps_gcs / rps_vehicle_emu; an arrow A --> B says
some module of A imports B (lazy imports count, ``if TYPE_CHECKING`` ones do not)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
DOC = ROOT / "docs" / "architecture.md"
BEGIN, END = "<!-- graph:begin (python -m tools.architecture --write) -->", "<!-- graph:end -->"


def _node(module: str) -> str:
    """rps_gcs.session.link -> rps_gcs.session; rps_gcs.process -> rps_gcs.process."""
    parts = module.split(".")
    return ".".join(parts[:2])


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    return ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)


def _imports(tree: ast.Module) -> set[str]:
    guarded = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            guarded |= {id(n) for n in ast.walk(node)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in guarded:
            continue
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.add(node.module)
    return out


def edges() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for path in sorted(SRC.rglob("*.py")):
        me = _node(_module_name(path))
        deps = graph.setdefault(me, set())
        for imp in _imports(ast.parse(path.read_text())):
            if imp.split(".")[0] in ("rps_gcs", "rps_vehicle_emu") and _node(imp) != me:
                deps.add(_node(imp))
    return graph


def mermaid() -> str:
    graph = edges()
    lines = ["```mermaid", "flowchart LR"]
    for top in ("rps_gcs", "rps_vehicle_emu"):
        lines.append(f"  subgraph {top}")
        lines += [f"    {n.replace('.', '_')}[{n.split('.', 1)[1] if '.' in n else n}]"
                  for n in sorted(graph) if n.split(".")[0] == top and n != top]
        lines.append("  end")
    for a in sorted(graph):
        for b in sorted(graph[a]):
            if a != top_of(a) and b != top_of(b):
                lines.append(f"  {a.replace('.', '_')} --> {b.replace('.', '_')}")
    lines.append("```")
    return "\n".join(lines)


def top_of(n: str) -> str:
    return n.split(".")[0]


def write() -> None:
    text = DOC.read_text()
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    DOC.write_text(f"{head}{BEGIN}\n{mermaid()}\n{END}{tail}")


if __name__ == "__main__":
    write() if "--write" in sys.argv[1:] else print(mermaid())
