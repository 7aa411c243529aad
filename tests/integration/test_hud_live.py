"""The HUD and 3D view of a real flight (rps-gcs against rps-emu through the Case II link, the
session's shared flight): kept in run.rrd at display.record_hud_rate_hz (drawn live at
display.hud_rate_hz) from before engagement to the end, the
banner and the link badge saying what the station knows."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from rps_gcs.config.gcs import DisplayConfig
from rps_gcs.display.rerun_display import TIMELINE, read_strips2d

pytestmark = pytest.mark.exclusive  # the flights of test_gcs_loop.py (exclusive: it says why), flown once for both


def column(rrd, entity: str, name: str):
    chunks = list(RrdReader(str(rrd)).stream().filter(content=entity, is_static=False))
    tbl = pa.Table.from_batches([c.to_record_batch() for c in chunks])
    t = np.asarray(tbl.column(TIMELINE).combine_chunks().cast(pa.int64()).to_numpy(zero_copy_only=False)) * 1e-9
    values = tbl.column(name).combine_chunks().to_pylist()
    order = np.argsort(t, kind="stable")
    return t[order], [values[i] for i in order]


def test_recorded_hud_at_its_rate_with_banner_and_badge(case2_flights):
    out, s = case2_flights["clean"]
    rrd = out / "run.rrd"
    rate = DisplayConfig().record_hud_rate_hz
    t, delayed = read_strips2d(rrd, "/hud/fpm/delayed")
    assert len(t) > 10
    period = np.median(np.diff(t))
    assert period == pytest.approx(1.0 / rate, rel=0.15)
    engaged = s["engaged_at_s"]
    tq, quick = read_strips2d(rrd, "/hud/fpm/quickened")
    drawn = [tk for tk, q in zip(tq, quick) if len(q)]
    assert drawn and min(drawn) >= engaged - 1.0 / rate  # a prediction only once engaged
    tb, banner = column(rrd, "/hud/banner", "Points2D:labels")
    before = [b[0] for tk, b in zip(tb, banner) if tk < engaged - 0.1]
    after = [b[0] for tk, b in zip(tb, banner) if tk > engaged + 0.1]
    assert before and set(before) == {"NOT ENGAGED"}
    assert after and set(after) == {""}
    tl, badge = column(rrd, "/hud/badge", "Points2D:labels")
    late = [b[0] for tk, b in zip(tl, badge) if tk > engaged + 2.0]
    rtts = [float(b.split()[1]) for b in late]  # "RTT 0.52 s  horizon ...": the measured round trip
    assert late and float(np.median(rtts)) == pytest.approx(0.5, abs=0.03)
    # a TIMESYNC answered late on a loaded machine reads long (up to 1.5 s seen), never short
    assert min(rtts) >= 0.45, sorted(set(rtts))
    tw, _ = column(rrd, "/world/vehicle/predicted", "Transform3D:translation")
    assert len(tw) == len(t)
