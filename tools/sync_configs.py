"""Copy configs/ into the packages (make sync-configs: python -m tools.sync_configs): the packaged
files are the defaults when --config is absent (rps_gcs/config/packaged.py).
tests/test_packaged_configs.py checks they match."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def destinations(rel: Path) -> list[Path]:
    """Where the shipped copies of configs/``rel`` live: the station's files in rps_gcs (it ships
    alone), the emulator's (emu*.toml) in rps_vehicle_emu, the simulation's cases and campaign
    specs (configs/campaigns/, whose ``base = "../case2.toml"`` finds the packaged case beside
    them) in rps_sim; the airframe vehicle*.toml, which an emulator and a case both name as
    ``file = "vehicle.toml"`` beside them, in both."""
    if rel.parts[0] == "airframes" or rel.name.startswith("gcs"):
        packages = ["rps_gcs"]
    elif rel.parts[0] != "campaigns" and rel.name.startswith("emu"):
        packages = ["rps_vehicle_emu"]
    elif rel.parts[0] != "campaigns" and rel.name.startswith("vehicle"):
        packages = ["rps_vehicle_emu", "rps_sim"]
    else:
        packages = ["rps_sim"]
    return [ROOT / "src" / package / "configs" / rel for package in packages]


def main() -> int:
    for src in sorted((ROOT / "configs").rglob("*.toml")):
        for dst in destinations(src.relative_to(ROOT / "configs")):
            dst.parent.mkdir(parents=True, exist_ok=True)
            if not dst.exists() or dst.read_bytes() != src.read_bytes():
                shutil.copyfile(src, dst)
                print(f"{src.relative_to(ROOT)} -> {dst.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
