"""Every TOML kind under configs/, its model and its files; writes docs/config-schema/.

    python -m rps_sim.config_schema            # (re)write docs/config-schema/<kind>.schema.json
    python -m rps_sim.config_schema --check    # exit 1 when a committed schema is stale

Here rather than in rps_gcs.config because this package sees both sides' models (the ground
station never imports the vehicle).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pydantic import BaseModel

from rps_gcs.airframe.profile import AirframeProfileFile
from rps_gcs.config.gcs import GcsFile
from rps_gcs.config.schema_export import stale_schemas, write_schemas
from rps_vehicle_emu.config import AirframeFile
from rps_vehicle_emu.emu.config import EmuFile
from rps_sim.campaign.spec import CampaignSpec
from rps_sim.config import SimConfigFile

# kind -> (model, the configs/ files of that kind, as globs relative to configs/)
KINDS: dict[str, tuple[type[BaseModel], tuple[str, ...]]] = {
    "gcs": (GcsFile, ("gcs*.toml",)),
    "emu": (EmuFile, ("emu*.toml",)),
    "sim-case": (SimConfigFile, ("case*.toml", "jsbsim_*.toml")),
    "vehicle": (AirframeFile, ("vehicle*.toml",)),
    "airframe-profile": (AirframeProfileFile, ("airframes/*.toml",)),
    "campaign": (CampaignSpec, ("campaigns/*.toml",)),
}
SCHEMA_DIR = Path("docs/config-schema")


def models() -> dict[str, type[BaseModel]]:
    return {kind: model for kind, (model, _) in KINDS.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m rps_sim.config_schema", description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=SCHEMA_DIR, help="directory (default: docs/config-schema)")
    p.add_argument("--check", action="store_true", help="compare instead of writing; exit 1 when stale")
    args = p.parse_args(argv)
    if args.check:
        stale = stale_schemas(models(), args.out)
        for kind in stale:
            print(f"{args.out}/{kind}.schema.json: stale (run: make config-schema)", file=sys.stderr)
        return 1 if stale else 0
    for path in write_schemas(models(), args.out):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
