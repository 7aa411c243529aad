"""JSON Schema of a config file kind, written from its model (docs/configuration.md).

An editor pointed at the schema (Taplo / Even Better TOML) completes keys, shows each field's
bounds and description, and flags a bad value while typing; the loader stays the authority.
The table of kinds lives with the package that can see every model
(``python -m rps_sim.config_schema``): the ground station never imports the vehicle.
"""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import BaseModel
from pydantic.json_schema import GenerateJsonSchema

__all__ = ["json_schema", "render", "write_schemas", "stale_schemas"]

DRAFT = "https://json-schema.org/draft/2020-12/schema"


class TomlJsonSchema(GenerateJsonSchema):
    """TOML has no null: an optional field is one that may be left out, not one set to null."""

    def nullable_schema(self, schema):
        return self.generate_inner(schema["schema"])

    def default_schema(self, schema):
        out = super().default_schema(schema)
        if out.get("default", 0) is None:
            del out["default"]
        return out


def json_schema(model: type[BaseModel], kind: str) -> dict:
    """The model's validation schema, with the draft and the kind's name at the top."""
    body = model.model_json_schema(mode="validation", schema_generator=TomlJsonSchema)
    return {"$schema": DRAFT, "$id": f"{kind}.schema.json", **body}


def render(model: type[BaseModel], kind: str) -> str:
    return json.dumps(json_schema(model, kind), indent=2, ensure_ascii=False) + "\n"


def write_schemas(kinds: dict[str, type[BaseModel]], out_dir: str | Path) -> list[Path]:
    """Write ``<kind>.schema.json`` for each kind; returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for kind, model in kinds.items():
        p = out / f"{kind}.schema.json"
        p.write_text(render(model, kind))
        written.append(p)
    return written


def stale_schemas(kinds: dict[str, type[BaseModel]], out_dir: str | Path) -> list[str]:
    """The kinds whose committed schema file is missing or differs from the model's."""
    out = Path(out_dir)
    return [kind for kind, model in kinds.items()
            if not (out / f"{kind}.schema.json").is_file()
            or (out / f"{kind}.schema.json").read_text() != render(model, kind)]
