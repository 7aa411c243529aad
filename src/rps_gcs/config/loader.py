"""Read TOML into frozen dataclasses, rejecting bad input with file, key and reason.

The one place where configuration text becomes typed values. Every dataclass used as a
config section declares its fields with plain annotations (``float``, ``int``, ``bool``,
``str``, ``Literal[...]``, ``tuple[float, ...]``, a nested dataclass, or ``X | None``) and may
define ``validate(self) -> None`` raising ``ValueError`` with a reason; ``build`` turns that
into a :class:`ConfigError` naming the file and the dotted key.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Literal, get_args, get_origin, get_type_hints

__all__ = ["ConfigError", "load_toml", "build", "parse_override", "apply_overrides"]


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""

    def __init__(self, file: str | Path | None, key: str, reason: str):
        self.file = str(file) if file is not None else "<override>"
        self.key = key
        self.reason = reason
        super().__init__(f"{self.file}: {key}: {reason}")


def load_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; a syntax error becomes a ConfigError naming the file."""
    p = Path(path)
    try:
        with p.open("rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(p, "<file>", "file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(p, "<file>", f"not valid TOML: {exc}") from None


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _coerce(value: Any, tp: Any, file: Any, key: str) -> Any:
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, file, key)
            except ConfigError as exc:
                errors.append(exc.reason)
        raise ConfigError(file, key, " or ".join(errors))
    if origin is Literal:
        allowed = get_args(tp)
        if value not in allowed:
            raise ConfigError(file, key, f"must be one of {', '.join(map(repr, allowed))}, got {value!r}")
        return value
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(file, key, f"expected a list, got {type(value).__name__}")
        item_tp = args[0]
        return tuple(_coerce(v, item_tp, file, f"{key}[{i}]") for i, v in enumerate(value))
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(file, key, f"expected a table, got {type(value).__name__}")
        return build(tp, value, file, key)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(file, key, f"expected true or false, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(file, key, f"expected a number, got {value!r}")
        v = float(value)
        if v != v or v in (float("inf"), float("-inf")):
            raise ConfigError(file, key, f"must be finite, got {value!r}")
        return v
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(file, key, f"expected an integer, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(file, key, f"expected a string, got {value!r}")
        return value
    raise ConfigError(file, key, f"unsupported field type {_type_name(tp)}")  # our bug, not the user's


def build(cls: type, table: dict[str, Any], file: str | Path | None = None, prefix: str = "") -> Any:
    """Build dataclass ``cls`` from a TOML table. Unknown keys are errors; missing keys
    take the field default or are errors when there is none."""
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for name in table:
        if name not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(file, _join(prefix, name), f"unknown key (known keys: {known})")
    kwargs = {}
    for name, f in fields.items():
        key = _join(prefix, name)
        if name in table:
            kwargs[name] = _coerce(table[name], hints[name], file, key)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            if dataclasses.is_dataclass(hints[name]):
                kwargs[name] = build(hints[name], {}, file, key)
            else:
                raise ConfigError(file, key, "required key is missing")
    try:
        obj = cls(**kwargs)
        validate = getattr(obj, "validate", None)
        if validate is not None:
            validate()
    except ConfigError:
        raise
    except ValueError as exc:
        field, _, reason = str(exc).partition(": ")
        if field in fields and reason:
            raise ConfigError(file, _join(prefix, field), reason) from None
        raise ConfigError(file, prefix or "<root>", str(exc)) from None
    return obj


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"link.uplink_delay_s=0.4"`` -> (["link", "uplink_delay_s"], 0.4).

    The value is read as a TOML value (numbers, booleans, quoted strings, arrays); a bare
    word that is not valid TOML is taken as a string, so ``controller.kind=lqr`` works."""
    if "=" not in text:
        raise ConfigError(None, text, "an override must look like section.key=value")
    dotted, _, raw = text.partition("=")
    path = [p for p in dotted.strip().split(".") if p]
    if not path:
        raise ConfigError(None, text, "an override needs a key before '='")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return path, value


def apply_overrides(table: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Return a deep copy of ``table`` with each ``section.key=value`` override applied."""
    out = json.loads(json.dumps(table))
    for text in overrides:
        path, value = parse_override(text)
        node = out
        for part in path[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(None, ".".join(path), f"{part!r} is a value, not a section")
            node = child
        node[path[-1]] = value
    return out
