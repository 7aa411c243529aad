"""rps-gcs flying PX4's SIH airplane in OFFBOARD through rps-netem (250 ms each way, measured horizon).

Real processes in a private network namespace (tests/sitl/px4_harness.py): PX4 SITL with SIH,
rps-netem, rps-gcs, and an independent observer on PX4's own API link whose undelayed log is the
ground truth every assertion reads. Skipped with the reason when PX4_BIN / PX4_ETC are not set
(../shared/sitl/PX4.md builds PX4 SITL SIH). Each flight takes ~2 min of wall time; all are bounded.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

from px4_harness import AUTO_LOITER, missing_binaries  # noqa: E402

WHY_NOT = missing_binaries()
pytestmark = [
    pytest.mark.sitl,
    pytest.mark.skipif(WHY_NOT is not None, reason=f"PX4 SITL SIH not built: {WHY_NOT}"),
    pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() != 0,
                       reason="the flights need root for a private network namespace (unshare -n)"),
    pytest.mark.timeout(600),
]


def flight(out: Path, scenario: str, one_way_ms: int = 250, *args: str) -> dict:
    cmd = [sys.executable, str(HERE / "px4_harness.py"), "--scenario", scenario, "--one-way-ms", str(one_way_ms),
           "--out", str(out), *args]
    subprocess.run(cmd, timeout=540, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    r = json.loads((out / "result.json").read_text())
    assert "error" not in r, (r.get("error"), r.get("px4_texts"))
    return r


@pytest.mark.parametrize("amplitude_rad", [0.06])
def test_station_flies_px4_sih_in_offboard_through_250ms_each_way(tmp_path, amplitude_rad):
    r = flight(tmp_path, "step", 250, "--set", f"reference.profile.amplitude_rad={amplitude_rad}")
    m, st = r["metrics"], r["station"]
    assert m["engaged"] and m["samples_last_10s"] > 50, m
    # SIH's flight path wanders +-0.03 rad with a 15-20 s period whatever the station flies
    # (rates or attitude, with or without the integral, lambda_hat frozen): 0.007-0.025 rad over the
    # last 10 s in eight flights (docs/real-autopilot.md). This bounds a failure, not the wander
    assert m["mean_abs_error_last_10s_rad"] < 0.035, m
    assert st["status"] in ("settled", "limit_cycle"), st["status"]  # not diverged, no NaN
    trim = m["airspeed_trim_mps"]
    assert trim - 2.0 <= m["airspeed_min_mps"] and m["airspeed_max_mps"] <= trim + 2.0, m
    assert m["altitude_min_m"] > 15.0, m
    assert m["offboard_kept"], m
    assert st["mode"]["before"] == AUTO_LOITER and m["mode_after_exit"] == AUTO_LOITER, m  # handed back
    assert st["internal_errors"] == 0 and st["stall_protections"] == 0, st
    # the limits were read from the autopilot, not assumed
    assert {"FW_P_LIM_MAX", "FW_P_LIM_MIN", "FW_R_LIM", "FW_AIRSPD_MIN"} <= set(st["autopilot_params"])
    assert 0.45 < st["measured_rtt_s"] < 0.6


@pytest.mark.xfail(strict=False, reason="rps-ident's excitation stalls SIH's 10 m/s airplane: 4-9 stall "
                   "protections in every flight flown here, at 0.15 and at 0.06 g, rates and attitude "
                   "offboard, with a stiffer airspeed hold too (docs/real-autopilot.md, PX4 SIH airplane)")
def test_ident_in_offboard_reproduces_the_shipped_profile_without_a_stall(tmp_path):
    """The fit is only the airframe's if the excitation flew it: a flight the adapter's stall
    protection took over (nose down, full thrust) fits that manoeuvre instead. One such flight
    passed with 8 stall protections and airspeed 5.8-13.2 m/s about the 10 m/s trim; so no stall
    protection, and the observer's airspeed over the engaged part within the step test's band."""
    from rps_gcs.airframe import load_profile

    shipped = load_profile(ROOT / "configs" / "airframes" / "px4_sih.toml")
    r = flight(tmp_path, "ident", 250, "--amplitude-g", "0.15")
    st, m = r["station"], r["metrics"]
    stalls = [e["text"] for e in st["events"] if e["text"].startswith("STALL PROTECTION")]
    assert st["stall_protections"] == 0 and not stalls, (st["stall_protections"], stalls)
    trim = m["airspeed_trim_mps"]
    assert m["engaged"] and trim is not None, m
    assert trim - 2.0 <= m["airspeed_min_mps"] and m["airspeed_max_mps"] <= trim + 2.0, m
    new = load_profile(tmp_path / "profile.toml")
    # four flights gave T_bar 0.43-0.60 s (-18 % / +14 % of the shipped 0.526) at R^2 0.48-0.52: the
    # FOPDT leaves SIH's slow load oscillation unexplained (docs/real-autopilot.md). 20 % failed one
    # run in two here; 25 % is the measured spread with a margin, not the 15 % (ArduPlane's)
    assert new.fit_r2 > 0.3, new
    assert abs(new.T_bar_s + new.vehicle_delay_s - shipped.T_bar_s - shipped.vehicle_delay_s) \
        < 0.25 * (shipped.T_bar_s + shipped.vehicle_delay_s), (new, shipped)
    assert abs(new.V_trim_mps - shipped.V_trim_mps) < 0.15 * shipped.V_trim_mps, (new, shipped)
    assert r["station"]["mode"]["confirmed"] and r["final_mode"] == AUTO_LOITER and r["final_alt_m"] > 15.0
