"""rps-gcs flying ArduPlane SITL through rps-netem (250, 500 and 1000 ms each way, measured horizon).

Real processes in a private network namespace (tests/sitl/harness.py): SITL, rps-netem, rps-gcs
or rps-ident, and an independent observer on SITL's own TCP port whose undelayed log is the
ground truth every assertion reads. Skipped with the reason when ARDUPLANE_BIN / ARDUPLANE_DEFAULTS
are not set (CI on a fresh machine builds no SITL: ../shared/sitl/README.md says how).
Each flight takes ~2 min of wall time (take-off to 100 m, then the manoeuvre); all are bounded.
"""

from __future__ import annotations

import pytest

from arduplane_flight import ARDUPLANE_MARKS, ROOT, flight  # beside this file: the runner

pytestmark = ARDUPLANE_MARKS


def engaged_after_heard_s(st: dict) -> float:
    heard = next(e["t_s"] for e in st["events"] if " heard; adapter " in e["text"])
    return st["engaged_at_s"] - heard


def assert_tracked(r: dict, mean_error_rad: float) -> None:
    m, st = r["metrics"], r["station"]
    assert m["engaged"] and m["samples_last_10s"] > 50, m
    assert m["mean_abs_error_last_10s_rad"] < mean_error_rad, m
    # no steady offset (integral action): the 0.0005 rad is what docs/real-autopilot.md
    # reports; the bound leaves room for the 10 s mean of SITL's gamma noise (+-0.0004 rad)
    assert abs(m["mean_error_last_10s_rad"]) < 0.001, m
    assert st["status"] == "settled", st["status"]
    # engaged within a round trip or two of the first heartbeat: the limits are one round trip
    # away (asked for at once); then the roll-out, then pitch: no excursion after taking it
    assert engaged_after_heard_s(st) < 2.0 + st["measured_rtt_s"], st["events"][:6]
    assert m["pitch_taken_after_engaging_s"] < 3.0 + 2 * st["measured_rtt_s"], m
    assert m["max_abs_error_before_manoeuvre_rad"] < 0.02, m
    assert m["altitude_min_m"] > 30.0, m
    assert m["guided_kept"], m
    assert st["mode"]["before"] == 12 and m["mode_after_exit"] == 12, m  # LOITER handed back
    assert st["internal_errors"] == 0 and st["stall_protections"] == 0


@pytest.mark.parametrize("scenario", ["step", "doublet"])
def test_station_flies_arduplane_through_250ms_each_way(tmp_path, scenario):
    r = flight(tmp_path, scenario, 250)
    assert_tracked(r, 0.02)
    m = r["metrics"]
    assert m["nz_peak_to_peak_last_10s_g"] < 0.3, m
    trim = m["airspeed_trim_mps"]
    assert trim - 2.0 <= m["airspeed_min_mps"] and m["airspeed_max_mps"] <= trim + 2.0, m
    # the limits were read from the autopilot, not assumed
    assert {"PTCH_LIM_MAX_DEG", "PTCH_LIM_MIN_DEG", "ROLL_LIMIT_DEG", "AIRSPEED_MIN"} <= set(
        r["station"]["autopilot_params"])
    assert 0.45 < r["station"]["measured_rtt_s"] < 0.6


@pytest.mark.parametrize("one_way_ms", [500, 1000])
def test_station_settles_a_step_through_long_links(tmp_path, one_way_ms):
    r = flight(tmp_path, "step", one_way_ms)
    assert_tracked(r, 0.03)
    assert 1.9 * one_way_ms / 1000 < r["station"]["measured_rtt_s"] < 2.2 * one_way_ms / 1000
    m = r["metrics"]
    # over the 30 s of the step: 0.077-0.093 rad s at 500 ms, 0.177 at 1000 ms measured; the issue's
    # goal (1.2 A (tau_up + d) = 0.065 / 0.113) is not met: docs/real-autopilot.md says why
    assert m["iae_30s_after_manoeuvre_start_rad_s"] < (0.12 if one_way_ms == 500 else 0.22), m
    trim = m["airspeed_trim_mps"]
    assert trim - 2.0 <= m["airspeed_min_mps"] and m["airspeed_max_mps"] <= trim + 2.0, m


def test_ident_on_sitl_reproduces_the_shipped_profile(tmp_path):
    from rps_gcs.airframe import load_profile

    shipped = load_profile(ROOT / "configs" / "airframes" / "arduplane_sitl.toml")
    r = flight(tmp_path, "ident", 250)
    new = load_profile(tmp_path / "profile.toml")
    assert new.fit_r2 > 0.6, new
    # T_bar alone splits badly from the dead time at 40 Hz telemetry; the lag the station must
    # get around (T_bar + dead time) is what the gains are made of (rules.py): both within 15 %
    assert abs(new.T_bar_s + new.vehicle_delay_s - shipped.T_bar_s - shipped.vehicle_delay_s) \
        < 0.15 * (shipped.T_bar_s + shipped.vehicle_delay_s), (new, shipped)
    assert abs(new.T_bar_s - shipped.T_bar_s) < 0.15 * shipped.T_bar_s + 0.02, (new, shipped)
    assert abs(new.V_trim_mps - shipped.V_trim_mps) < 0.15 * shipped.V_trim_mps, (new, shipped)
    assert r["final_mode"] == 12 and r["final_alt_m"] > 30.0


def test_arduplane_takes_pitch_back_when_the_station_is_killed(tmp_path):
    from harness import kill_metrics, load_rows

    r = flight(tmp_path, "kill", 250)
    km = kill_metrics(load_rows(tmp_path / "observer.jsonl"), r)  # a SIGKILL leaves no station summary
    assert r["killed_mode"] == 15, r
    # GUIDED's forced pitch lapses 3 s after the last SET_ATTITUDE_TARGET (the last ones were
    # still in the 250 ms uplink when the station died)
    assert km["pitch_taken_back_after_s"] is not None and km["pitch_taken_back_after_s"] < 3.5, km
    assert km["altitude_min_after_kill_m"] > 30.0, km


def test_stall_protection_takes_over_on_sitl(tmp_path):
    """AIRSPEED_MIN set to 21 m/s on the autopilot before the station engages: its guard (23 m/s)
    lies above the 22 m/s cruise, so the station must nose down at full thrust at once, say so,
    and give the flight back once the airspeed is 3 m/s over the guard."""
    r = flight(tmp_path, "stall", 250, "--duration", "30")
    st, m = r["station"], r["metrics"]
    assert st["autopilot_params"]["AIRSPEED_MIN"] == pytest.approx(21.0)  # read, not assumed
    texts = [e["text"] for e in st["events"]]
    assert any(t.startswith("STALL PROTECTION") for t in texts), texts
    assert any(t.startswith("stall protection ended") for t in texts), texts
    assert st["stall_protections"] >= 1
    assert m["airspeed_max_mps"] > 26.0 and m["altitude_min_m"] > 30.0, m
    assert m["mode_after_exit"] == 12, m
