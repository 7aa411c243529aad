"""rps-sim as a user runs it: files written, keys present, recording readable and consistent."""

import json
import subprocess
import sys

import numpy as np
import pytest

from rps_gcs.display.rerun_display import DEG, read_series

REQUIRED = {"controller", "predictor", "uplink_delay_s", "downlink_delay_s", "predictor_horizon_s",
            "iae_theta_rad_s", "final_abs_error_rad", "max_abs_error_after_10s_rad",
            "n_yc_peak_to_peak_last_5s_g", "lambda_hat_final", "status", "Phi", "Theta", "sim_wall_s"}


def rps_sim(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "rps_sim.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def case2_run(tmp_path_factory, configs_dir):
    out = tmp_path_factory.mktemp("case2")
    p = rps_sim(configs_dir / "case2.toml", "--out", out)
    assert p.returncode == 0, p.stderr
    return out, p.stdout


def test_metrics_json_has_the_documented_keys(case2_run):
    out, stdout = case2_run
    m = json.loads((out / "metrics.json").read_text())
    assert REQUIRED <= set(m)
    assert m["controller"] == "spasm" and m["predictor"] == "history"
    assert m["status"] in ("settled", "limit_cycle", "diverged", "nan")
    np.testing.assert_allclose(np.round(m["Phi"], 3), [[1, 0.009], [0, 0.168]])
    assert "run.rrd" in stdout and m["status"] in stdout


def test_figures_are_written(case2_run):
    out, _ = case2_run
    names = {p.name for p in (out / "figures").glob("*.png")}
    assert {"tracking.png", "prediction.png", "sliding_surface.png", "command.png", "lambda_hat.png"} <= names
    assert all((out / "figures" / n).stat().st_size > 10_000 for n in names)


def test_recording_holds_the_display_and_agrees_with_metrics(case2_run):
    out, _ = case2_run
    m = json.loads((out / "metrics.json").read_text())
    t_ref, ref = read_series(out / "run.rrd", "/fpa/ref")
    t_tru, tru = read_series(out / "run.rrd", "/fpa/truth")
    t_pred, pred = read_series(out / "run.rrd", "/fpa/predicted")
    _, nyc = read_series(out / "run.rrd", "/ctrl/n_yc")
    assert len(ref) == len(tru) == len(pred) > 1000
    assert ref[-1] == pytest.approx(0.35 * DEG, abs=0.01)
    assert abs(ref[-1] - tru[-1]) / DEG == pytest.approx(m["final_abs_error_rad"], abs=1e-9)
    last = t_ref >= t_ref[-1] - 5.0
    assert np.ptp(nyc[last]) == pytest.approx(m["n_yc_peak_to_peak_last_5s_g"], rel=1e-6)
    # the quickened display leads the delayed telemetry: at 1 s the prediction is ahead
    _, delayed = read_series(out / "run.rrd", "/fpa/delayed")
    i = np.searchsorted(t_pred, 1.0)
    assert pred[i] > delayed[i] > 0


def test_overrides_and_seed(tmp_path, configs_dir):
    p = rps_sim(configs_dir / "case2.toml", "--out", tmp_path, "--set", "controller.kind=lqr",
                "--set", "predictor.kind=none", "--set", "link.uplink_delay_s=0.1", "--seed", "5",
                "--set", "sim.duration_s=5", "--no-figures", "--no-rrd")
    assert p.returncode == 0, p.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert (m["controller"], m["predictor"], m["uplink_delay_s"], m["seed"]) == ("lqr", "none", 0.1, 5)
    assert m["lambda_hat_final"] is None
    assert not (tmp_path / "run.rrd").exists()


def test_bad_config_exits_2_naming_file_key_reason(tmp_path, configs_dir):
    p = rps_sim(configs_dir / "case2.toml", "--out", tmp_path, "--set", "link.uplink_delay_s=-3")
    assert p.returncode == 2
    assert "link.uplink_delay_s" in p.stderr and "must lie in [0, 5]" in p.stderr


def test_margin_command_brackets_the_failure(configs_dir):
    p = rps_sim("margin", configs_dir / "case2.toml", "--set", "controller.kind=lqr", "--set", "predictor.kind=none",
                "--set", "sim.duration_s=20", "--max-delay", "1.5", "--step", "0.5", "--criterion", "settled", "--json",
                timeout=280)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["margin_s"] is not None and r["first_failure_s"] is not None
    assert r["margin_s"] < r["first_failure_s"] <= r["margin_s"] + 0.5
    assert any(st == "settled" for d, st in r["trace"] if abs(d - r["margin_s"]) < 1e-9)
    assert r["first_failure_status"] in ("limit_cycle", "diverged", "nan")


def test_fixed_predictor_holds_the_nominal_delay_while_the_link_sweeps(configs_dir):
    """case2 leaves predictor.*_delay_s unset: --fixed-predictor once still followed the link,
    so DSMC looked stable at 1.5 s either way. Held at the nominal 0.25 + 0.25 s, it is not."""
    common = ["margin", configs_dir / "case2.toml", "--set", "controller.kind=dsmc", "--max-delay", "1.5",
              "--step", "1.5", "--criterion", "settled", "--json"]
    known = rps_sim(*common)
    held = rps_sim(*common, "--fixed-predictor")
    assert known.returncode == 0 and held.returncode == 0, known.stderr + held.stderr
    known, held = json.loads(known.stdout), json.loads(held.stdout)
    assert known["at_grid_end"] and known["predictor_delay_s"] is None
    assert held["predictor_delay_s"] == [0.25, 0.25]
    assert not held["at_grid_end"] and 0.5 < held["margin_s"] < held["first_failure_s"] < 1.5
    assert dict(map(tuple, held["trace"]))[1.5] != "settled"


def test_fixed_predictor_keeps_a_predictor_delay_the_config_sets(configs_dir):
    from rps_sim.margin import delay_sets, nominal_predictor_delays

    case2 = str(configs_dir / "case2.toml")
    assert nominal_predictor_delays(case2) == (0.25, 0.25)
    assert nominal_predictor_delays(case2, ["predictor.uplink_delay_s=0.4"]) == (0.4, 0.25)
    assert nominal_predictor_delays(str(configs_dir / "case1.toml")) == (0.0, 0.0)
    sets = delay_sets([], 2.0, 0.5, (0.25, 0.25))
    assert "link.uplink_delay_s=1.0" in sets and "predictor.uplink_delay_s=0.25" in sets
    assert "predictor.downlink_delay_s=1.0" in delay_sets([], 2.0, 0.5, None)


def test_margin_default_is_the_linear_criterion_and_says_so(configs_dir):
    """The README's command gives the stability margin docs/results.md trusts (the linearised
    sampled loop: 2.31 s for the default LQR without a predictor), names its criterion and
    rounds the delays it prints."""
    p = rps_sim("margin", configs_dir / "case2.toml", "--set", "controller.kind=lqr", "--set", "predictor.kind=none",
                timeout=280)
    assert p.returncode == 0, p.stderr
    last = p.stdout.strip().splitlines()[-1]
    assert last.startswith("delay margin (criterion linear: the linearised sampled loop): 2.31"), last
    assert "first failure at 2.320 s" in last


def test_a_cold_fast_engine_is_said_before_it_compiles(configs_dir, monkeypatch, capsys):
    """The first fast run after an install or an update compiles for minutes: rps-sim says so
    (and nothing when the cache is warm, or when the config runs on the reference engine)."""
    from rps_sim import cli
    from rps_sim.config import load_sim_config
    from rps_sim.fast import jit_cache

    case2 = load_sim_config(configs_dir / "case2.toml", [])
    for warm, cfg, said in ((False, case2, True), (True, case2, False),
                            (False, load_sim_config(configs_dir / "jsbsim_f16_case2.toml", []), False)):
        monkeypatch.setattr(jit_cache, "is_warm", lambda warm=warm: warm)
        cli._say_if_compiling(cfg)
        err = capsys.readouterr().err
        assert ("compiling the fast engine's kernels" in err) is said, (warm, err)
