"""The config files shipped inside the packages (importlib.resources), used when ``--config`` is
absent, so every tool runs from any directory with its default file.

The repository's ``configs/`` is where they are edited; the packages carry copies
(``make sync-configs``; tests/test_packaged_configs.py fails when a copy drifts):
``rps_gcs/configs/`` holds the station's files (gcs*.toml, airframes/), since ``rps_gcs`` ships
alone; ``rps_vehicle_emu/configs/`` the emulator's (emu*.toml, vehicle.toml); ``rps_sim/configs/``
the simulation's cases and campaigns.
"""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path

STATION_PACKAGE = "rps_gcs"
VEHICLE_PACKAGE = "rps_vehicle_emu"
SIM_PACKAGE = "rps_sim"


def packaged_dir(package: str) -> Path:
    """The folder of ``package``'s shipped configs (a real folder: setuptools installs unzipped)."""
    return Path(str(resources.files(package) / "configs"))


def packaged_config(package: str, name: str) -> Path:
    """The shipped file ``name`` (e.g. ``gcs.toml``, ``airframes/px4_sih.toml``) of ``package``."""
    return packaged_dir(package) / name


def resolve_config(text: str | None, package: str, default: str, tool: str) -> Path:
    """The file ``--config`` names; its packaged default when ``text`` is None; a packaged file
    of the same name when ``text`` (e.g. ``configs/case2.toml``, written as the docs write it)
    does not exist here, said on stderr. Anything else is returned as given (the loader's
    error names it)."""
    if text is None:
        return packaged_config(package, default)
    given = Path(text)
    if given.exists() or given.is_absolute():
        return given
    parts = given.parts[1:] if given.parts[:1] == ("configs",) else given.parts
    for pkg in dict.fromkeys((package, STATION_PACKAGE, VEHICLE_PACKAGE, SIM_PACKAGE)):
        candidate = packaged_dir(pkg).joinpath(*parts)
        if parts and candidate.is_file():
            print(f"{tool}: {text}: not found here, using the packaged {candidate}", file=sys.stderr)
            return candidate
    return given
