"""Copy configs/ into the packages (make sync-configs): the packaged files are the defaults when
--config is absent (rps_gcs/config/packaged.py). tests/test_packaged_configs.py checks they match."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def destination(rel: Path) -> Path:
    """Where the shipped copy of configs/``rel`` lives: the station's files in rps_gcs (it ships
    alone), the emulator's and simulation's in rps_vehicle_emu, the campaign specs
    (configs/campaigns/, whose ``base = "../case2.toml"`` finds the packaged case beside them)
    in rps_vehicle_emu/configs/campaigns/."""
    station = rel.parts[0] == "airframes" or rel.name.startswith("gcs")
    return ROOT / "src" / ("rps_gcs" if station else "rps_vehicle_emu") / "configs" / rel


def main() -> int:
    for src in sorted((ROOT / "configs").rglob("*.toml")):
        dst = destination(src.relative_to(ROOT / "configs"))
        dst.parent.mkdir(parents=True, exist_ok=True)
        if not dst.exists() or dst.read_bytes() != src.read_bytes():
            shutil.copyfile(src, dst)
            print(f"{src.relative_to(ROOT)} -> {dst.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
