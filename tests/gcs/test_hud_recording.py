"""The HUD and 3D view in a recording: a lockstep flight written with the station's display,
read back; the quickened marker leads the delayed one by the prediction horizon."""

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from rps_gcs.display.rerun_display import TIMELINE, Display, blueprint, read_strips2d
from rps_sim.config import load_sim_config
from rps_sim.lockstep import run
from rps_sim.record import hud_frames, write_rrd

HUD_RATE_HZ = 25.0


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    cfg = load_sim_config("configs/case2.toml", ["sim.duration_s=12", "sim.plant_rate_hz=500",
                                                 "station.control_rate_hz=50", "controller.spasm.epsilon=1.0",
                                                 "reference.profile.amplitude_rad=0.1",  # all in view
                                                 # the predictor's own model: the prediction is exact
                                                 "vehicle.model=first_order", "uncertainty.enabled=false"])
    r = run(cfg)
    path = tmp_path_factory.mktemp("hud") / "run.rrd"
    write_rrd(r, path, hud_rate_hz=HUD_RATE_HZ)
    return r, path


def test_recording_holds_hud_and_world_entities_at_the_hud_rate(flight):
    r, path = flight
    summary = RrdReader(str(path)).stream().collect().summary()
    duration = r.array("t_s")[-1]
    expected = int(duration * HUD_RATE_HZ) + 1
    for entity in ("/hud/horizon", "/hud/ladder", "/hud/fpm/delayed", "/hud/fpm/quickened", "/hud/command",
                   "/hud/tapes", "/hud/g/n_y", "/hud/g/n_yc", "/hud/labels", "/hud/badge", "/hud/banner",
                   "/world/predicted/path", "/world/predicted/now",
                   "/world/vehicle/predicted", "/world/vehicle/delayed", "/world/reference"):
        rows = sum(int(line.split("rows=")[1].split()[0]) for line in summary.splitlines()
                   if line.startswith(entity + " ") and "static=False" in line)
        assert rows == expected, entity
    assert "/world/track " in summary and "/hud/frame " in summary  # the track (1 Hz) and the static parts


def _gamma_deg(path, entity):
    """Gamma drawn by a marker: its height above the horizon at zero roll; the marker's centre
    is the mean of its first (circle or diamond) vertices."""
    t, horizon = read_strips2d(path, "/hud/horizon")
    t_m, marker = read_strips2d(path, entity)
    assert np.array_equal(t, t_m)
    first = 16 if entity.endswith("delayed") else 4  # circle: 16 segments; diamond: 4
    centre_y = np.array([m[:first, 0, 1].mean() for m in marker])
    horizon_y = np.array([h[0, :, 1].mean() for h in horizon])
    return t, horizon_y - centre_y


def test_quickened_marker_leads_the_delayed_marker_by_the_horizon(flight):
    r, path = flight
    t, g_delayed = _gamma_deg(path, "/hud/fpm/delayed")
    _, g_quick = _gamma_deg(path, "/hud/fpm/quickened")
    np.testing.assert_allclose(g_delayed, np.degrees(r.array("theta_delayed_rad")[::2]), atol=1e-3)
    horizon = r.ticks[-1].horizon_s
    lags = np.arange(0.0, 1.5, 1.0 / HUD_RATE_HZ)
    err = [np.mean((np.interp(t, t + lag, g_quick) - g_delayed)[t > 2.0] ** 2) for lag in lags]
    best = lags[int(np.argmin(err))]
    assert best == pytest.approx(horizon, abs=1.0 / HUD_RATE_HZ + 1e-9)


@pytest.mark.parametrize("layout", ["pilot", "hud", "engineer", "both"])
def test_blueprint_layouts(layout):
    blueprint(layout=layout)


def test_the_hud_layout_is_the_hud_alone():
    """The lightest picture for a browser rendering in software (docs/performance.md: the 3D view
    beside it cost most of the browser's frame)."""
    views = blueprint(layout="hud").root_container.contents
    assert [type(v).__name__ for v in views] == ["Spatial2DView"] and views[0].origin == "/hud"


def test_blueprint_rejects_unknown_layout():
    with pytest.raises(ValueError, match="layout"):
        blueprint(layout="cockpit")


def _rows(path):
    """{entity: [(time ns, {component: value})] in time order} of a recording's temporal rows."""
    out = {}
    for chunk in RrdReader(str(path)).stream().filter(is_static=False):
        rb = chunk.to_record_batch()
        comps = sorted(k for k in rb.schema.names if ":" in k)
        tbl = rb.select(comps).to_pydict()
        t_ns = rb.column(TIMELINE).cast(pa.int64()).to_pylist()
        for i, t in enumerate(t_ns):
            out.setdefault(chunk.entity_path, []).append((t, {c: tbl[c][i] for c in comps}))
    return {e: sorted(rows, key=lambda row: row[0]) for e, rows in out.items()}


def test_the_hud_as_columns_is_the_hud_frame_by_frame(flight, tmp_path):
    """write_rrd logs the HUD with Display.log_hud_series (one send_columns an entity): the
    recording holds the rows log_hud gives frame by frame: the 12 HUD and 6 3D-view entities, row by
    row, value by value."""
    r, _ = flight
    frames = hud_frames(r, HUD_RATE_HZ)
    with Display(tmp_path / "frames.rrd") as d:
        for f in frames:
            d.log_hud(f)
    with Display(tmp_path / "columns.rrd") as d:
        d.log_hud_series(frames)
    by_frame, by_column = _rows(tmp_path / "frames.rrd"), _rows(tmp_path / "columns.rrd")
    assert len(by_frame) == 18 and by_frame.keys() == by_column.keys()
    for entity, rows in by_frame.items():
        assert len(rows) > 1 and rows == by_column[entity], entity


@pytest.mark.parametrize("layout", ["pilot", "hud", "engineer", "both"])
def test_the_viewer_follows_the_newest_data(layout):
    """A browser that comes up late shows the picture of now, not the flight from take-off at 1x
    (it did: docs/performance.md, the pilot's picture)."""
    assert blueprint(layout=layout).time_panel.play_state == "following"
