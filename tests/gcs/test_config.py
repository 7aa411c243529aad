"""Bad configs fail with the file, the key and the reason."""

import shutil
from pathlib import Path

import pytest

from rps_gcs.config import ConfigError, apply_overrides, parse_override
from rps_sim.config import load_sim_config


def _write(tmp_path, configs_dir, text_edit):
    shutil.copy(configs_dir / "vehicle.toml", tmp_path / "vehicle.toml")
    src = (configs_dir / "case2.toml").read_text()
    p = tmp_path / "bad.toml"
    p.write_text(text_edit(src))
    return p


@pytest.mark.parametrize("edit, key, reason", [
    (lambda s: s.replace("[link]\n", "[link]\nuplink_dely_s = 0.3\n"), "link.uplink_dely_s", "unknown key"),
    (lambda s: s.replace("uplink_delay_s = 0.25", 'uplink_delay_s = "fast"'), "link.uplink_delay_s",
     "expected a number"),
    (lambda s: s.replace("uplink_delay_s = 0.25", "uplink_delay_s = -0.1"), "link.uplink_delay_s",
     "must lie in [0, 5]"),
    (lambda s: s.replace('kind = "spasm"', 'kind = "pid"'), "controller.kind", "must be one of"),
    (lambda s: s.replace("plant_rate_hz = 1000", "plant_rate_hz = 100"), "sim.plant_rate_hz", ">= 500"),
    (lambda s: s.replace("enabled = true", "enabled = 1"), "uncertainty.enabled", "true or false"),
    (lambda s: s.replace("lambda_max = 0.4", "lambda_max = 0.05"), "controller.spasm.lambda_max", "lambda_min"),
    (lambda s: s.replace("control_rate_hz = 200.0", "control_rate_hz = 300.0"), "station.control_rate_hz", "divide"),
    (lambda s: s + "\n[", "<file>", "not valid TOML"),
])
def test_bad_config_names_file_key_and_reason(tmp_path, configs_dir, edit, key, reason):
    p = _write(tmp_path, configs_dir, edit)
    with pytest.raises(ConfigError) as exc:
        load_sim_config(p)
    assert exc.value.file == str(p)
    assert exc.value.key == key
    assert reason in exc.value.reason
    assert str(p) in str(exc.value) and key in str(exc.value)


def test_bad_airframe_file_is_named(tmp_path, configs_dir):
    p = _write(tmp_path, configs_dir, lambda s: s)
    (tmp_path / "vehicle.toml").write_text((configs_dir / "vehicle.toml").read_text()
                                           .replace("mass_kg = 6000.0", "mass_kg = -1.0"))
    with pytest.raises(ConfigError) as exc:
        load_sim_config(p)
    assert exc.value.file.endswith("vehicle.toml") and exc.value.key == "airframe.mass_kg"


def test_missing_file_is_reported(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_sim_config(tmp_path / "nope.toml")


def test_an_empty_vehicle_file_is_a_config_error_not_a_crash(tmp_path, configs_dir):
    p = _write(tmp_path, configs_dir, lambda s: s.replace('file = "vehicle.toml"', 'file = ""'))
    with pytest.raises(ConfigError, match="cannot read"):
        load_sim_config(p)


def test_overrides_parse_toml_values_and_bare_words():
    assert parse_override("link.uplink_delay_s=0.4") == (["link", "uplink_delay_s"], 0.4)
    assert parse_override("controller.kind=lqr") == (["controller", "kind"], "lqr")
    assert parse_override("uncertainty.enabled=false") == (["uncertainty", "enabled"], False)
    t = apply_overrides({"a": {"b": 1}}, ["a.c=2", "d.e.f=3"])
    assert t == {"a": {"b": 1, "c": 2}, "d": {"e": {"f": 3}}}
    with pytest.raises(ConfigError):
        parse_override("novalue")


def test_override_of_a_bad_value_is_rejected_with_its_key(configs_dir):
    with pytest.raises(ConfigError) as exc:
        load_sim_config(configs_dir / "case2.toml", ["link.downlink_delay_s=-1"])
    assert exc.value.key == "link.downlink_delay_s"


def test_models_built_in_code_are_frozen_strict_and_take_positional_fields():
    from pydantic import ValidationError

    from rps_gcs.control.spasm import SpasmParams
    from rps_vehicle_emu.vehicle.params import Disturbance

    assert Disturbance(0.06, 0.5) == Disturbance(amplitude=0.06, omega_radps=0.5)
    assert SpasmParams(c=20).c == 20.0 and isinstance(SpasmParams(c=20).c, float)  # an int is a float, as in TOML
    with pytest.raises(ValidationError):
        SpasmParams(c=True)  # but a bool is not
    with pytest.raises(ValidationError):
        SpasmParams().c = 3.0
    with pytest.raises(TypeError):
        Disturbance(0.06, 0.5, 1.0)


def test_a_typo_in_a_set_override_is_blamed_on_the_override_not_the_file():
    """Issue 31, item 3: `--set controler.kind=lqr` was reported as `.../configs/gcs.toml:
    controler: unknown key`, as if the packaged file were broken."""
    from rps_gcs.config.gcs import load_gcs_config
    from rps_gcs.config.loader import ConfigError

    packaged = Path(__file__).resolve().parents[2] / "configs" / "gcs.toml"
    for override, key in (("controler.kind=lqr", "controler"), ("link.uplink_delay_s=-3", "link.uplink_delay_s"),
                          ("station.nonsense=1", "station.nonsense")):
        with pytest.raises(ConfigError) as e:
            load_gcs_config(packaged, ["link.downlink_delay_s=0.3", override])
        assert e.value.file == f"--set {override}" and e.value.key == key, str(e.value)


def _packaged(name: str) -> Path:
    return Path(__file__).resolve().parents[2] / "configs" / name


def test_an_unknown_key_names_the_closest_known_one_in_a_set_and_in_a_file(tmp_path, configs_dir):
    from rps_gcs.config.gcs import load_gcs_config

    for override, hint in (("controler.kind=lqr", "did you mean controller?"),
                           ("controller.kidn=lqr", "did you mean controller.kind?"),
                           ("controller.spasm.lamda_max=0.4", "did you mean controller.spasm.lambda_max?")):
        with pytest.raises(ConfigError) as e:
            load_gcs_config(_packaged("gcs.toml"), [override])
        assert e.value.file == f"--set {override}" and hint in e.value.reason, str(e.value)
        assert "(known keys: " in e.value.reason
    p = _write(tmp_path, configs_dir, lambda s: s.replace("[link]\n", "[link]\nuplink_dely_s = 0.3\n"))
    with pytest.raises(ConfigError) as e:
        load_sim_config(p, ["controller.kind=lqr"])  # an override elsewhere does not take the blame
    assert e.value.file == str(p) and "did you mean link.uplink_delay_s?" in e.value.reason
    with pytest.raises(ConfigError) as e:
        load_sim_config(_packaged("case2.toml"), ["zzz.q=1"])
    assert "did you mean" not in e.value.reason  # nothing close: no guess


@pytest.mark.parametrize("override, key", [("nope", "nope"), ("=3", "<empty>"),
                                           ("link.uplink_delay_s.x=1", "link.uplink_delay_s.x")])
def test_a_malformed_set_is_told_against_itself(override, key):
    from rps_gcs.config.gcs import load_gcs_config

    with pytest.raises(ConfigError) as e:
        load_gcs_config(_packaged("gcs.toml"), ["link.downlink_delay_s=0.3", override])
    assert (e.value.file, e.value.key) == (f"--set {override}", key)
    assert str(e.value).startswith(f"--set {override}: {key}: ")


def test_the_checks_after_validation_blame_the_set_that_broke_them(tmp_path, configs_dir):
    """The rules checked after the model (a rate that must divide, an airframe profile that must
    exist) named the packaged file for a value a --set gave."""
    from rps_gcs.config.gcs import load_gcs_config

    for load, name, override, key in (
            (load_sim_config, "case2.toml", "station.control_rate_hz=300", "station.control_rate_hz"),
            (load_sim_config, "case2.toml", "link.timesync_hz=7", "link.timesync_hz"),
            (load_gcs_config, "gcs.toml", "airframe.profile=nope.toml", "airframe.profile")):
        with pytest.raises(ConfigError) as e:
            load(_packaged(name), [override])
        assert (e.value.file, e.value.key) == (f"--set {override}", key), str(e.value)
    p = _write(tmp_path, configs_dir, lambda s: s.replace("control_rate_hz = 200.0", "control_rate_hz = 300.0"))
    with pytest.raises(ConfigError) as e:
        load_sim_config(p, ["link.uplink_delay_s=0.3"])
    assert (e.value.file, e.value.key) == (str(p), "station.control_rate_hz")  # the file's own value


def test_the_command_lines_print_the_override_not_the_packaged_file(capsys):
    from rps_gcs.cli import main as gcs
    from rps_vehicle_emu.emu.cli import main as emu

    assert gcs(["--set", "controler.kind=lqr", "--print-config"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("rps-gcs: --set controler.kind=lqr: controler: unknown key; did you mean controller?")
    assert "gcs.toml" not in err
    assert emu(["--uplink", "delay 250ms bogus 3"]) == 2  # refused before any socket is opened
    err = capsys.readouterr().err.strip()
    assert err.startswith("rps-emu: config error: --uplink delay 250ms bogus 3: link.uplink: 'bogus'"), err
    assert emu(["--set", 'link.downlink="bogus 3"']) == 2
    assert capsys.readouterr().err.startswith("rps-emu: config error: --set link.downlink=\"bogus 3\": link.downlink:")
