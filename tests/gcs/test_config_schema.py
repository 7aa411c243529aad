"""The JSON Schemas in docs/config-schema/ are the models' own, and every shipped config fits its model."""

from pathlib import Path

import pytest

from rps_gcs.config import build, load_toml
from rps_sim.config_schema import KINDS, main, models

ROOT = Path(__file__).resolve().parents[2]
SCHEMAS = ROOT / "docs" / "config-schema"
SHIPPED = sorted((ROOT / "configs").rglob("*.toml"))


def _kinds_of(path: Path) -> list[str]:
    rel = path.relative_to(ROOT / "configs")
    return [kind for kind, (_, globs) in KINDS.items() if any(rel.match(g) and len(rel.parts) == len(Path(g).parts)
                                                              for g in globs)]


def test_the_committed_schemas_are_up_to_date(capsys):
    assert main(["--check", "--out", str(SCHEMAS)]) == 0, capsys.readouterr().err
    assert sorted(p.name for p in SCHEMAS.glob("*.schema.json")) == sorted(f"{k}.schema.json" for k in KINDS)


def test_a_stale_schema_is_reported(tmp_path):
    assert main(["--out", str(tmp_path)]) == 0
    (tmp_path / "gcs.schema.json").write_text("{}\n")
    assert main(["--check", "--out", str(tmp_path)]) == 1


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(ROOT)) for p in SHIPPED])
def test_every_shipped_config_validates_against_its_model(path):
    kinds = _kinds_of(path)
    assert len(kinds) == 1, f"{path}: matched by {kinds} (add it to rps_sim.config_schema.KINDS)"
    build(models()[kinds[0]], load_toml(path), path)


def test_the_schema_carries_bounds_and_descriptions():
    import json

    gcs = json.loads((SCHEMAS / "gcs.schema.json").read_text())
    link = gcs["$defs"]["GcsLink"]["properties"]["uplink_delay_s"]
    assert (link["minimum"], link["maximum"]) == (0, 5.0)
    assert gcs["additionalProperties"] is False
    assert "description" in gcs["$defs"]["GcsStation"]["properties"]["target_system"]
