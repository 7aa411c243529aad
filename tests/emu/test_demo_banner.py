"""The demo's banner names what the emulator flew (it once said "paper Case II" for JSBSim too)."""

from pathlib import Path

from rps_vehicle_emu.demo import plant_of

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def test_the_banner_names_the_paper_model_or_the_jsbsim_aircraft():
    assert plant_of(CONFIGS / "emu.toml") == "the paper's model, Case II"
    assert plant_of(CONFIGS / "emu_jsbsim.toml") == "JSBSim f16"
    assert plant_of(CONFIGS / "emu_jsbsim_c172p.toml") == "JSBSim c172p"
