"""Airframe profiles: what rps-ident measured on one vehicle, and the rule that turns it into
the station's model and gains (docs/real-autopilot.md, "Airframe profiles")."""

from rps_gcs.airframe.profile import AirframeProfile, load_profile, write_profile
from rps_gcs.airframe.rules import PAPER, derive_settings

__all__ = ["AirframeProfile", "load_profile", "write_profile", "derive_settings", "PAPER"]
