"""Where the harness lives stays as tests/support/__init__.py says: one launcher and one port helper
in tests/support/, imported by name (no sys.path edits but bench/_repo.py's, no file loaded by
path from bench/ or tools/), and no test module imported by bench/, tools/, tests/support/ or
another test module (what two test modules share is a helper in tests/support/)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREES = ("tests", "bench", "tools")
PATH_ENTRY = ROOT / "bench" / "_repo.py"  # the one sys.path entry: the repository root, for bench scripts
PORT_HELPER = ROOT / "tests" / "support" / "ports.py"


def _sources() -> dict[Path, ast.Module]:
    return {p: ast.parse(p.read_text(), str(p)) for tree in TREES for p in sorted((ROOT / tree).rglob("*.py"))}


SOURCES = _sources()


def _calls(tree: ast.Module, dotted: str):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and ast.unparse(node.func).endswith(dotted):
            yield node


def _imported(tree: ast.Module):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            yield node.module
            yield from (f"{node.module}.{a.name}" for a in node.names)


def _where(path: Path, node: ast.AST) -> str:
    return f"{path.relative_to(ROOT)}:{node.lineno}"


def test_only_bench_repo_edits_sys_path():
    edits = [_where(p, n) for p, t in SOURCES.items() if p != PATH_ENTRY
             for kind in ("sys.path.insert", "sys.path.append") for n in _calls(t, kind)]
    assert not edits, f"import through tests.support / tools instead (pyproject's pythonpath): {edits}"


def test_nothing_loads_a_bench_or_tools_file_by_path():
    loads = [_where(p, n) for p, t in SOURCES.items() for n in _calls(t, "spec_from_file_location")
             if re.search(r"\b(bench|tools)\b", ast.unparse(n))]
    assert not loads, f"import tools.<name> (or move what is shared to tests/support): {loads}"


def test_bench_tools_and_support_import_no_test_module():
    shared = [p for p in SOURCES if p.relative_to(ROOT).parts[:2] == ("tests", "support")
              or p.relative_to(ROOT).parts[0] in ("bench", "tools")]
    imports = [f"{p.relative_to(ROOT)}: {name}" for p in shared for name in _imported(SOURCES[p])
               if any(part.startswith("test_") for part in name.split("."))]
    assert not imports, f"what a test module and another place share belongs in tests/support: {imports}"


def test_no_test_module_imports_another():
    tests = [p for p in SOURCES if p.name.startswith("test_")]
    imports = [f"{p.relative_to(ROOT)}: {name}" for p in tests for name in _imported(SOURCES[p])
               if (name.startswith("tests.") or name.startswith("test_"))  # by package, or by bare name
               and any(part.startswith("test_") for part in name.split("."))]
    assert not imports, f"move what test modules share to tests/support: {imports}"


def test_one_free_port_helper():
    helpers = [_where(p, n) for p, t in SOURCES.items() if p != PORT_HELPER for n in ast.walk(t)
               if isinstance(n, ast.FunctionDef) and re.search(r"free\w*port", n.name)
               and not n.name.startswith("test_")]
    assert not helpers, f"use tests.support.ports.free_port: {helpers}"
