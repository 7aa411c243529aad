"""The base of every configuration section: a frozen pydantic model whose bounds are declared once.

Strict as the TOML loader always was: a float field takes an integer or a float (stored as a
float) but never a boolean, a string or a non-finite number; an integer field refuses 3.0 and
``true``; a boolean takes only ``true``/``false``; a string only a string. Unknown keys are
errors. Cross-field rules are ``model_validator(mode="after")`` methods raising
``ValueError("field: reason")``, so the loader can name the key (``rps_gcs.config_base.loader``).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict

__all__ = ["ConfigModel"]


class ConfigModel(BaseModel):
    """Frozen, strict, no unknown keys. Fields may also be given positionally, in declaration
    order, as the dataclasses these models replace allowed (``Disturbance(0.06, 0.5)``)."""

    # the JSON Schema title of a field is its TOML key (not pydantic's "T Bar S")
    model_config = ConfigDict(frozen=True, extra="forbid", strict=True, allow_inf_nan=False,
                              field_title_generator=lambda name, info: name)

    def __init__(self, /, *args: Any, **data: Any) -> None:
        if args:
            names = list(type(self).model_fields)
            if len(args) > len(names):
                raise TypeError(f"{type(self).__name__} takes at most {len(names)} positional arguments")
            for name, value in zip(names, args):
                if name in data:
                    raise TypeError(f"{type(self).__name__} got two values for {name!r}")
                data[name] = value
        super().__init__(**data)
