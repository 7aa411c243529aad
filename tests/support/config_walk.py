"""Generated bad configs: walk a config model, make one wrong value per leaf, load it.

For every leaf field (pydantic ``model_fields``, nested models followed) a wrong-type value
is written into a copy of a real config file and loaded through the real loader; numeric
leaves are also tried with out-of-range candidates, and which ones the model refuses is
recorded (bounds are detected by trying, not listed by hand).
"""

from __future__ import annotations

import json
import math
import types
import typing
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

from pydantic import BaseModel

RANGE_CANDIDATES = (-1e9, -1.0, 0.0, 1e9)


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def leaves(cls: type[BaseModel], prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted path, type) of every field that is not itself a model, depth first."""
    out = []
    for name, info in cls.model_fields.items():
        tp = info.annotation
        path = f"{prefix}.{name}" if prefix else name
        if _is_model(tp):
            out += leaves(tp, path)
        else:
            out.append((path, tp))
    return out


def schema_leaves(schema: dict, node: dict | None = None, prefix: str = "") -> set[str]:
    """The dotted paths of every property of a JSON Schema that is not an object with
    properties: pydantic's own account of the fields, to check the walk against."""
    node = schema if node is None else node
    if "$ref" in node:
        node = schema["$defs"][node["$ref"].rsplit("/", 1)[-1]]
    out: set[str] = set()
    for name, sub in node.get("properties", {}).items():
        path = f"{prefix}.{name}" if prefix else name
        target = schema["$defs"][sub["$ref"].rsplit("/", 1)[-1]] if "$ref" in sub else sub
        out |= schema_leaves(schema, target, path) if "properties" in target else {path}
    return out


def _base(tp: Any) -> set:
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return set().union(*(_base(a) for a in get_args(tp)))
    if origin is Literal:
        return {"literal"}
    if origin is tuple:
        return {"tuple"}
    return {tp}


def wrong_type_value(tp: Any) -> Any:
    """A TOML value no annotation of this kind accepts."""
    kinds = _base(tp)
    if kinds & {float, int}:
        return "not-a-number"
    if kinds & {"tuple"}:
        return "not-a-list"
    if kinds & {bool}:
        return "yes"
    if kinds & {"literal"}:
        return 12345
    if kinds & {str}:
        return 12345
    return [[1, 2], {"x": 1}]


def is_numeric(tp: Any) -> bool:
    return bool(_base(tp) & {float, int}) and bool not in _base(tp)


def candidate_values(tp: Any) -> list:
    if int in _base(tp) and float not in _base(tp):
        return [int(v) for v in RANGE_CANDIDATES]
    return list(RANGE_CANDIDATES)


def set_path(table: dict, path: str, value: Any) -> dict:
    out = json.loads(json.dumps(table))
    node = out
    parts = path.split(".")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int,)):
        return str(v)
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def dump_toml(table: dict) -> str:
    """Enough TOML for config files: scalars first, then one [section] per nested table."""
    lines: list[str] = []

    def emit(node: dict, prefix: str) -> None:
        subs = {k: v for k, v in node.items() if isinstance(v, dict) and not _inline(v)}
        for k, v in node.items():
            if k not in subs:
                lines.append(f"{json.dumps(k)} = {_toml_value(v)}")
        for k, v in subs.items():
            name = f"{prefix}.{json.dumps(k)}" if prefix else json.dumps(k)
            lines.append(f"[{name}]")
            emit(v, name)

    emit(table, "")
    return "\n".join(lines) + "\n"


def _inline(d: dict) -> bool:
    return False


def write(tmp: Path, name: str, table: dict) -> Path:
    p = tmp / name
    p.write_text(dump_toml(table))
    return p
