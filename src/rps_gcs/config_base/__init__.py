"""The base every configuration is built on: TOML read in one place into frozen, validated
pydantic models (``ConfigModel``), errors naming file, key and reason (``ConfigError``).

A leaf: it imports nothing of rps_gcs, so every package that declares its own parameters
(control, pilot, airframe, the emulator's and the simulation's files) builds on it, and
``rps_gcs.config`` (the station's sections, which gather those parameters) sits above them."""

from rps_gcs.config_base.loader import (ConfigError, apply_overrides, blame, build, load_toml, override_help,
                                        parse_override)
from rps_gcs.config_base.model import ConfigModel

__all__ = ["ConfigError", "ConfigModel", "build", "load_toml", "apply_overrides", "parse_override", "blame",
           "override_help"]
