"""Configuration: the station's sections (``schema``, ``gcs``), gathering the parameters each
law declares beside itself, on the leaf base ``rps_gcs.config_base`` (re-exported here)."""

from rps_gcs.config_base import (ConfigError, ConfigModel, apply_overrides, blame, build, load_toml, override_help,
                                 parse_override)

__all__ = ["ConfigError", "ConfigModel", "build", "load_toml", "apply_overrides", "parse_override", "blame",
           "override_help"]
