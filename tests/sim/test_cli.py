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
    return subprocess.run([sys.executable, "-m", "rps_vehicle_emu.sim.cli", *map(str, args)],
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
                "--set", "sim.duration_s=20", "--max-delay", "1.5", "--step", "0.5", "--json", timeout=280)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["margin_s"] is not None and r["first_failure_s"] is not None
    assert r["margin_s"] < r["first_failure_s"] <= r["margin_s"] + 0.5
    assert any(st == "settled" for d, st in r["trace"] if abs(d - r["margin_s"]) < 1e-9)
    assert r["first_failure_status"] in ("limit_cycle", "diverged", "nan")
