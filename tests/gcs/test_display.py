"""The display module: a pure blueprint, a recording that reads back, a web viewer on loopback only."""

import time
import urllib.request

import numpy as np
import pytest
import rerun.blueprint as rrb

from rps_gcs.display.rerun_display import Display, blueprint, read_series
from tests.support.ports import free_port


def test_blueprint_is_a_pure_value():
    a, b = blueprint(20.0), blueprint(20.0)
    assert isinstance(a, rrb.Blueprint)
    assert type(a) is type(b)


def test_live_and_bulk_logging_read_back(tmp_path):
    path = tmp_path / "d.rrd"
    with Display(path) as d:
        for k in range(100):
            d.log_scalars(k * 0.02, {"fpa/ref": float(k), "ctrl/s": float("nan")})
        d.log_columns("ny/truth", np.arange(10) * 0.1, np.arange(10) * 2.0)
        d.log_event(1.0, "failsafe: test", "ERROR")
    t, v = read_series(path, "/fpa/ref")
    np.testing.assert_allclose(v, np.arange(100.0))
    np.testing.assert_allclose(t, np.arange(100) * 0.02, atol=1e-9)
    assert read_series(path, "/ctrl/s")[1].size == 0  # NaN is not logged
    assert read_series(path, "/ny/truth")[1][-1] == 18.0


def test_web_viewer_serves_on_loopback_only(tmp_path):
    web, grpc = free_port("tcp"), free_port("tcp")
    d = Display(tmp_path / "w.rrd", viewer="web", web_port=web, grpc_port=grpc)
    try:
        status = None
        for _ in range(50):  # bounded: up to ~10 s for the server to come up
            try:
                status = urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=1).status
                break
            except OSError:
                time.sleep(0.2)
        assert status == 200
        assert d.web_url.startswith(f"http://127.0.0.1:{web}/")
        with open("/proc/net/tcp") as f:  # listening sockets: local address must be 127.0.0.1
            rows = [line.split() for line in f.readlines()[1:]]
        mine = [r for r in rows if r[3] == "0A" and int(r[1].split(":")[1], 16) in (web, grpc)]
        assert mine and all(r[1].split(":")[0] == "0100007F" for r in mine)
    finally:
        d.close()
    assert d._server.poll() is not None  # the server went with the display


def test_a_minute_of_the_stations_logging_fits_100_mb_an_hour(tmp_path):
    """What rps-gcs logs in a minute with the shipped display config (10 scalars at the 50 Hz
    control rate, the HUD drawn at 25 Hz and kept at display.record_hud_rate_hz, a few events):
    every scalar row is kept, and the file stays under 100 MB per hour of flight."""
    from rps_gcs.config.gcs import DisplayConfig
    from rps_gcs.display.rerun_display import read_strips2d
    from tests.support.hud_frames import synthetic_frame

    cfg, path, names = DisplayConfig(), tmp_path / "m.rrd", [f"ctrl/x{i}" for i in range(10)]
    with Display(path, write_footer=False, record_hud_rate_hz=cfg.record_hud_rate_hz) as d:
        for k in range(50 * 60):
            t = k / 50.0
            d.log_scalars(t, {n: np.sin(t + i) for i, n in enumerate(names)})
            if k % 2 == 0:
                d.log_hud(synthetic_frame(k // 2, 25.0))
            if k % 500 == 0:
                d.log_event(t, "link: a note")
    mb_per_hour = path.stat().st_size / 1e6 * 60.0
    assert mb_per_hour < 100.0
    t, v = read_series(path, "/ctrl/x3")
    assert len(v) == 50 * 60 and np.allclose(v, np.sin(t + 3))
    t_hud, _ = read_strips2d(path, "/hud/horizon")
    assert len(t_hud) == pytest.approx(60 * cfg.record_hud_rate_hz, abs=2)
