"""``ConfigModel``'s former home, kept for callers outside rps_gcs; it lives in the leaf
``rps_gcs.config_base``."""

from rps_gcs.config_base.model import ConfigModel

__all__ = ["ConfigModel"]
