"""The ground station flying JSBSim's F-16 in the emulator (configs/emu_jsbsim.toml) through the
Case II link (0.25 s up, 0.25 s down), real processes on loopback: `make demo` with the other plant.
Both flights (the F-16 and the C172P) fly at once, as tests/integration/conftest.py's Case II pair
does: one flight's time instead of two."""

from __future__ import annotations

import json

import pytest

from tests.support.procs import finish, fly

pytest.importorskip("jsbsim")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    base = tmp_path_factory.mktemp("jsbsim")
    f16 = fly(base / "f16", 24.0, emu_config="emu_jsbsim.toml")
    # configs/gcs_jsbsim_c172p.toml: gains from configs/airframes/jsbsim_c172p.toml (rps-ident on
    # this emulator) by rps_gcs/airframe/rules.py; a 0.05 rad climb at 50 m/s through 0.25/0.25 s.
    c172p = fly(base / "c172p", 24.0, emu_config="emu_jsbsim_c172p.toml", gcs_config="gcs_jsbsim_c172p.toml")
    return {"f16": (base / "f16", finish(f16, 60)), "c172p": (base / "c172p", finish(c172p, 60))}


def test_case2_on_the_jsbsim_f16_settles_through_the_link(flights):
    out, s = flights["f16"]
    assert s["status"] == "settled", s
    assert s["final_abs_error_rad"] < 0.02
    assert s["n_yc_peak_to_peak_last_5s_g"] < 0.5
    assert s["internal_errors"] == 0
    assert s["measured_rtt_s"] == pytest.approx(0.5, abs=0.06)
    stats = [json.loads(line) for line in (out / "emu.log").read_text().splitlines() if line.startswith("{")]
    assert stats, "the emulator wrote no stats line"


def test_the_station_flies_the_jsbsim_c172p_with_its_identified_profile(flights):
    # measured: settled, final |e| 0.0026 rad, IAE 0.109 rad s
    out, s = flights["c172p"]
    assert s["status"] == "settled", s
    assert s["final_abs_error_rad"] < 0.01
    assert s["iae_theta_rad_s"] < 0.2
    assert s["measured_rtt_s"] == pytest.approx(0.5, abs=0.06)
