"""The packaged configs (the defaults when --config is absent) are copies of configs/ that cannot
drift, and every tool finds its default from any directory."""

import subprocess
import sys
from pathlib import Path

from tools import sync_configs as sync

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def test_every_config_has_an_identical_packaged_copy_and_nothing_else_is_packaged():
    repo = {p.relative_to(ROOT / "configs") for p in (ROOT / "configs").rglob("*.toml")}
    for rel in repo:
        for copy in sync.destinations(rel):
            assert copy.is_file(), f"configs/{rel} is not packaged: run make sync-configs"
            assert copy.read_bytes() == (ROOT / "configs" / rel).read_bytes(), \
                f"{copy} differs from configs/{rel}: run make sync-configs"
    packaged = {p for pkg in ("rps_gcs", "rps_vehicle_emu", "rps_sim")
                for p in (ROOT / "src" / pkg / "configs").rglob("*.toml")}
    assert packaged == {copy for rel in repo for copy in sync.destinations(rel)}


def test_the_packaged_files_are_found_through_importlib_resources():
    from rps_gcs.config.packaged import packaged_config

    assert packaged_config("rps_gcs", "gcs.toml").read_bytes() == (ROOT / "configs" / "gcs.toml").read_bytes()
    assert packaged_config("rps_vehicle_emu", "emu.toml").read_bytes() == (ROOT / "configs" / "emu.toml").read_bytes()


def test_print_config_from_another_directory_is_the_packaged_default_and_loads_back(tmp_path):
    r = subprocess.run([str(BIN / "rps-gcs"), "--print-config"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    (tmp_path / "effective.toml").write_text(r.stdout)
    from rps_gcs.config.gcs import load_gcs_config

    again = load_gcs_config(tmp_path / "effective.toml")
    assert again == load_gcs_config(ROOT / "configs" / "gcs.toml")


def test_a_docs_style_relative_path_falls_back_to_the_packaged_copy(tmp_path):
    r = subprocess.run([str(BIN / "rps-gcs"), "--config", "configs/gcs_arduplane.toml", "--print-config",
                        "--set", "station.sysid=200"], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "using the packaged" in r.stderr and "sysid = 200" in r.stdout


def test_the_campaign_specs_are_packaged_beside_the_cases_they_name(tmp_path, monkeypatch):
    """configs/campaigns/*.toml ship in rps_sim/configs/campaigns/, and a spec read
    from another directory finds its base case (``../case2.toml``) in the package."""
    from rps_gcs.config.packaged import packaged_config
    from rps_sim.campaign.spec import load_spec

    specs = sorted((ROOT / "configs" / "campaigns").glob("*.toml"))
    assert specs, "configs/campaigns/ holds the shipped campaigns"
    for spec in specs:
        assert sync.destinations(spec.relative_to(ROOT / "configs")) == \
            [ROOT / "src" / "rps_sim" / "configs" / "campaigns" / spec.name]
    monkeypatch.chdir(tmp_path)
    loaded = load_spec(packaged_config("rps_sim", "campaigns/delay_vs_estimate_error.toml"))
    assert loaded.base_path == packaged_config("rps_sim", "case2.toml").resolve()
