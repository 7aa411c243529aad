"""The crossover pilot model in the lockstep loop (Case II, the nonlinear vehicle): with 1 s
of total delay the pilot flying the delayed marker oscillates (a PIO) and the pilot flying the
quickened marker does not. The threshold is pilot_metrics' (10 % of the manoeuvre, settled
peak-to-peak): bench/pilot_delay.py shows settled loops far below it and oscillating ones far
above (docs/results.md); the test also asserts that gap."""

import pytest

from rps_sim.config import load_sim_config
from rps_sim.lockstep import run
from rps_sim.pilot_metrics import PIO_FRACTION, pilot_metrics


def fly(looks_at: str, delay_s: float) -> dict:
    cfg = load_sim_config("configs/case2.toml", [
        "pilot.source=model", f"pilot.model.looks_at={looks_at}", "pilot.model.crossover_radps=1.5",
        "pilot.model.lag_s=0.1", "controller.kind=direct", f"link.uplink_delay_s={delay_s / 2}",
        f"link.downlink_delay_s={delay_s / 2}", "sim.duration_s=30", "sim.plant_rate_hz=500",
        "station.control_rate_hz=100", "sim.telemetry_rate_hz=100"])
    return pilot_metrics(run(cfg))


@pytest.fixture(scope="module")
def at_one_second():
    return fly("delayed", 1.0), fly("quickened", 1.0)


def test_delayed_marker_pio_quickened_marker_none_at_one_second(at_one_second):
    delayed, quickened = at_one_second
    assert delayed["pio"] and not quickened["pio"]
    threshold = PIO_FRACTION * 0.35
    assert delayed["settled_pp_rad"] > 2 * threshold  # far above: a sustained oscillation
    assert quickened["settled_pp_rad"] < 0.5 * threshold  # far below
    assert quickened["iae_rad_s"] < 0.25 * delayed["iae_rad_s"]


def test_without_delay_the_markers_coincide_and_the_loop_settles():
    d, q = fly("delayed", 0.0), fly("quickened", 0.0)
    assert not d["pio"] and not q["pio"]
    assert d["iae_rad_s"] == pytest.approx(q["iae_rad_s"], rel=1e-6)
