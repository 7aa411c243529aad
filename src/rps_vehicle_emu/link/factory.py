"""Build a link direction from configuration: the one call the emulator processes make."""

from __future__ import annotations

from typing import Any

from .delay import FixedDelay
from .netem import NetemLink
from .spec import NetemSpec, parse_spec

__all__ = ["build_link"]


def build_link(spec: str | dict[str, Any] | NetemSpec | None, seed: int, direction: str) -> FixedDelay | NetemLink:
    """``None`` -> a transparent ``FixedDelay(0)``; a tc string, TOML table or NetemSpec ->
    a :class:`NetemLink` whose random streams derive from ``(seed, direction)``.

    Raises ValueError naming the bad token or key."""
    if spec is None:
        return FixedDelay(0.0)
    return NetemLink(parse_spec(spec), seed=seed, direction=direction)
