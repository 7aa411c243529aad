"""The loader's former home, kept for callers outside rps_gcs; it lives in the leaf
``rps_gcs.config_base``."""

from rps_gcs.config_base.loader import ConfigError, apply_overrides, build, load_toml, parse_override

__all__ = ["ConfigError", "load_toml", "build", "parse_override", "apply_overrides"]
