"""Issue 28, item 7: every load limit says what it bounds. ``controller.n_yc_max_g = 7`` let the
station command 8.0 g (it bounds the increment over 1 g), which its description did not say; the
keys keep their names, so the descriptions (and with them the JSON schemas and the docs) must."""

from __future__ import annotations

import re

from pydantic import BaseModel

from rps_gcs.config.gcs import GcsFile
from rps_vehicle_emu.config import AirframeFile
from rps_vehicle_emu.emu.config import EmuFile
from rps_sim.config import SimConfigFile

INCREMENT = "increment over 1 g"
TOTAL = "total (not an increment over 1 g)"
LOAD_LIMIT = re.compile(r"(^|_)(min|max|limit)(_|$)")


def load_limits(model: type[BaseModel], prefix: str = "") -> dict[str, str]:
    """Every field of ``model`` (nested) that limits a load in g: dotted key -> description."""
    out = {}
    for name, f in model.model_fields.items():
        ann = f.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out |= load_limits(ann, f"{prefix}{name}.")
        elif LOAD_LIMIT.search(name) and (name.endswith("_g") or " g " in f" {f.description or ''} "):
            out[prefix + name] = f.description or ""
    return out


STATION_SECTIONS = ("controller.", "pilot.")  # the station's commands: increments; the vehicle's: totals


def says_increment(text: str) -> bool:
    return INCREMENT in text and TOTAL not in text


def test_every_station_load_limit_says_it_bounds_the_increment_over_1_g():
    limits = load_limits(GcsFile)
    assert {"controller.n_yc_min_g", "controller.n_yc_max_g", "pilot.model.output_limit"} <= set(limits)
    for key, text in limits.items():
        assert says_increment(text), f"{key}: {text!r}"


def test_the_station_limits_name_the_total_they_allow():
    limits = load_limits(GcsFile)
    assert "total load command of 8 g" in limits["controller.n_yc_max_g"]
    assert "total load command of -2 g" in limits["controller.n_yc_min_g"]


def test_every_load_limit_of_every_config_says_increment_or_total():
    seen = set()
    for model in (GcsFile, AirframeFile, EmuFile, SimConfigFile):
        for key, text in load_limits(model).items():
            seen.add(key)
            if key.startswith(STATION_SECTIONS):
                assert says_increment(text), f"{model.__name__}: {key}: {text!r}"
            else:
                assert TOTAL in text, f"{model.__name__}: {key}: {text!r}"
    assert {"limits.n_yc_min_g", "limits.n_yc_max_g", "controller.n_yc_max_g"} <= seen
