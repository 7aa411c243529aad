"""Non-finite values at the MAVLink boundary: NaN and inf are valid IEEE floats on the wire,
so pymavlink packs and unpacks them without complaint. Both ends check here instead."""

from __future__ import annotations

import math


def finite(*values: float | None) -> bool:
    """Every value is a finite number (None, a value not yet measured, is not)."""
    return all(v is not None and math.isfinite(v) for v in values)


def has_non_finite_field(msg) -> bool:
    """Whether any float field (or float array element) of a message is NaN or inf."""
    for name in msg.get_fieldnames():
        v = getattr(msg, name)
        if isinstance(v, float) and not math.isfinite(v):
            return True
        if isinstance(v, (list, tuple)) and any(isinstance(x, float) and not math.isfinite(x) for x in v):
            return True
    return False
