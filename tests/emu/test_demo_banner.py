"""The demo's banner and the emulator's log name what the emulator flew (the banner once said
"paper Case II" for JSBSim too)."""

from pathlib import Path

from rps_vehicle_emu.demo import plant_of

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def test_the_banner_names_the_paper_model_or_the_jsbsim_aircraft():
    assert plant_of(CONFIGS / "emu.toml") == "the paper's model, Case II"
    assert plant_of(CONFIGS / "emu_jsbsim.toml") == "JSBSim f16"
    assert plant_of(CONFIGS / "emu_jsbsim_c172p.toml") == "JSBSim c172p"


def test_the_emulator_log_names_its_plant_first(capsys):
    """emu.log (the emulator's stderr) says what it flies in its first line, the ready line."""
    from rps_vehicle_emu.emu.cli import main

    for config, flies in (("emu.toml", "the paper's model (eqs. 1-3 of vehicle.toml)"),
                          ("emu_jsbsim_c172p.toml", "JSBSim c172p")):
        assert main(["--config", str(CONFIGS / config), "--duration", "0.1", "--gcs", "udpout:127.0.0.1:9"]) == 0
        first = capsys.readouterr().err.splitlines()[0]
        assert first.startswith("rps-emu: ready on udpout:127.0.0.1:9 ")
        assert first.endswith(f", plant 500 Hz: {flies}, config {CONFIGS / config}")
