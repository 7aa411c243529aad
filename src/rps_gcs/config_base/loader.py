"""Read TOML into frozen pydantic models, rejecting bad input with file, key and reason.

The one place where configuration text becomes typed values. Every config section is a
:class:`rps_gcs.config_base.model.ConfigModel`: its fields, bounds (``Field(ge=..., lt=...)``) and
cross-field rules are declared on the model. ``build`` validates a TOML table against it and
turns the first ``pydantic.ValidationError`` into a :class:`ConfigError` naming the file, the
dotted key and the reason, in the wording users already get (``must lie in [0, 5], got -0.1``).
"""

from __future__ import annotations

import difflib
import json
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, get_args, get_origin

from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel, ValidationError

__all__ = ["ConfigError", "load_toml", "build", "parse_override", "apply_overrides", "blame", "override_help"]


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
    except OSError as exc:  # a directory (vehicle.file = ""), no permission
        raise ConfigError(p, "<file>", f"cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(p, "<file>", f"not valid TOML: {exc}") from None
    except ValueError as exc:  # tomllib's int(): a literal of more than 4 300 digits (issue 28)
        raise ConfigError(p, "<file>", f"a number too long to read ({exc}); "
                                       "no config value needs more than a few digits") from None


def build(cls: type[BaseModel], table: dict[str, Any], file: str | Path | None = None, prefix: str = "",
          overrides: list[str] | tuple[str, ...] = ()) -> Any:
    """Validate a TOML table into model ``cls``. Unknown keys are errors; missing keys take
    the field default or are errors when there is none. An error in a key a ``--set`` override
    gave is blamed on that override, not on the file (a typo in ``--set controler.kind=lqr`` read
    as if the packaged gcs.toml were broken)."""
    try:
        return cls.model_validate(table)
    except ValidationError as exc:
        err = config_error(exc, cls, file, prefix)
        raise ConfigError(blame(err.key, file, overrides), err.key, err.reason) from None


def blame(key: str, file: str | Path | None, overrides: list[str] | tuple[str, ...] = ()) -> str | Path | None:
    """Whom an error in ``key`` is told against: ``--set TEXT``, the last override that set
    ``key``, a key inside it or made up its section; else ``file`` (the file's own value)."""
    for text in reversed(list(overrides)):
        dotted = text.partition("=")[0].strip()
        if dotted == key or dotted.startswith(key + ".") or key.startswith(dotted + "."):
            return f"--set {text}"
    return file


def config_error(exc: ValidationError, cls: type[BaseModel], file: str | Path | None, prefix: str = "") -> ConfigError:
    """The first error of ``exc`` (an unknown key before a bad value, as a reader fixes them)."""
    errors = exc.errors(include_url=False)
    first = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    key, owner, name = _locate(cls, first["loc"], first["type"] == "extra_forbidden")
    if first["type"] in ("value_error", "assertion_error"):
        field, sep, reason = str(first.get("ctx", {}).get("error", first["msg"])).partition(": ")
        rule_owner = _model(owner, name) if owner is not None else cls
        if sep and reason and field in rule_owner.model_fields:  # a model_validator's "field: reason"
            return ConfigError(file, _join(prefix, _join(key, field)), reason)
    same = [e for e in errors if _locate(cls, e["loc"], e["type"] == "extra_forbidden")[0] == key]
    dotted = _join(prefix, key)
    reasons = list(dict.fromkeys(_reason(e, owner, name, dotted) for e in same))  # a union: one reason per member
    return ConfigError(file, dotted or "<root>", " or ".join(reasons))


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _unwrap(tp: Any) -> Any:
    """The model class inside ``X | None``, or ``tp`` itself."""
    if get_origin(tp) in (typing.Union, types.UnionType):
        models = [a for a in get_args(tp) if _is_model(a)]
        return models[0] if len(models) == 1 else tp
    return tp


def _locate(cls: type[BaseModel], loc: tuple, extra: bool) -> tuple[str, type[BaseModel] | None, str | None]:
    """(dotted key, the model holding the leaf, the leaf's field name) of an error location.

    Parts past the last model field are pydantic's union-member tags and are dropped, except
    the unknown key of an ``extra_forbidden`` error (then the owner is the model that lacks
    it and the name None). An error on a whole nested model (its cross-field rule) gives the
    field that holds it; an error on the root model gives ("", None, None)."""
    key, node, owner, name = "", cls, None, None
    for i, part in enumerate(loc):
        if isinstance(part, int):
            key += f"[{part}]"
            if get_origin(node) is list and _is_model(item := _unwrap(get_args(node)[0])):
                node = item  # a list of tables ([[axis]]): the key goes on inside the item
            continue
        if _is_model(node) and part in node.model_fields:
            key, owner, name = _join(key, part), node, part
            node = _unwrap(node.model_fields[part].annotation)
        elif extra and i == len(loc) - 1 and _is_model(node):
            return _join(key, part), node, None
        else:
            break
    return key, owner, name


def _model(owner: type[BaseModel], name: str | None) -> type[BaseModel]:
    if name is None:
        return owner
    inner = _unwrap(owner.model_fields[name].annotation)
    return inner if _is_model(inner) else owner


def _num(v: Any) -> str:
    v = float(v)
    return str(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)


def _bounds(owner: type[BaseModel] | None, name: str | None) -> str | None:
    """"[0, 5]", "(0, 1.2]", ">= 500" from the field's Field(ge=, gt=, le=, lt=)."""
    if owner is None or name is None:
        return None
    lo = hi = None
    for m in owner.model_fields[name].metadata:
        if isinstance(m, Ge):
            lo = f"[{_num(m.ge)}"
        elif isinstance(m, Gt):
            lo = f"({_num(m.gt)}"
        elif isinstance(m, Le):
            hi = f"{_num(m.le)}]"
        elif isinstance(m, Lt):
            hi = f"{_num(m.lt)})"
    if lo and hi:
        return f"must lie in {lo}, {hi}"
    if lo:
        return f"must be {'>=' if lo[0] == '[' else '>'} {lo[1:]}"
    if hi:
        return f"must be {'<=' if hi[-1] == ']' else '<'} {hi[:-1]}"
    return None


_TYPE_REASONS = {
    "float_type": "expected a number", "float_parsing": "expected a number",
    "int_type": "expected an integer", "int_parsing": "expected an integer", "int_from_float": "expected an integer",
    "bool_type": "expected true or false", "bool_parsing": "expected true or false",
    "string_type": "expected a string", "finite_number": "must be finite",
}
_BOUND_TYPES = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")


def _reason(err: dict[str, Any], owner: type[BaseModel] | None, name: str | None, key: str = "") -> str:
    kind, value = err["type"], err.get("input")
    if kind == "missing":
        return "required key is missing"
    if kind == "extra_forbidden":
        known = sorted(owner.model_fields) if owner else []
        close = difflib.get_close_matches(str(err["loc"][-1]), known, n=1)  # the typo's likely intent
        hint = f"; did you mean {_join(key.rpartition('.')[0], close[0])}?" if close else ""
        return f"unknown key{hint} (known keys: {', '.join(known)})"
    if kind in _TYPE_REASONS:
        return f"{_TYPE_REASONS[kind]}, got {value!r}"
    if kind == "literal_error":
        return f"must be one of {err['ctx']['expected'].replace(' or ', ', ')}, got {value!r}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"expected a table, got {type(value).__name__}"
    if kind in _BOUND_TYPES:
        return f"{_bounds(owner, name) or err['msg']}, got {value!r}"
    if kind == "string_pattern_mismatch" and owner is not None and owner.model_fields[name].description:
        return f"expected {owner.model_fields[name].description}, got {value!r}"  # the description names the form
    if kind in ("value_error", "assertion_error"):
        return str(err.get("ctx", {}).get("error", err["msg"]))
    return err["msg"]


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"link.uplink_delay_s=0.4"`` -> (["link", "uplink_delay_s"], 0.4).

    The value is read as a TOML value (numbers, booleans, quoted strings, arrays); a bare
    word that is not valid TOML is taken as a string, so ``controller.kind=lqr`` works."""
    if "=" not in text:
        raise ConfigError(f"--set {text}", text.strip() or "<empty>", "an override must look like section.key=value")
    dotted, _, raw = text.partition("=")
    path = [p for p in dotted.strip().split(".") if p]
    if not path:
        raise ConfigError(f"--set {text}", "<empty>", "an override needs a key before '='")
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
                raise ConfigError(f"--set {text}", ".".join(path), f"{part!r} is a value, not a section")
            node = child
        node[path[-1]] = value
    return out


def override_help(example: str, what: str = "config value") -> str:
    """The help of a ``--set`` option: its grammar, with ``example`` (a working override)."""
    return (f"override one {what}, the key dotted as in the TOML file ([section] key -> section.key), the "
            f"value a TOML value (0.5, true, \"text\", [1, 2]; a bare word is a string); repeatable, applied in "
            f"order after the file (e.g. --set {example})")
