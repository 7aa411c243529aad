"""Every rerun call in rps lives here: the blueprint, static styles, live and bulk logging.

Entity tree (angles in degrees on the display, load factors in g):

- ``/fpa/ref``        pilot reference (prefiltered) gamma_ref
- ``/fpa/delayed``    flight-path angle from telemetry, as received (late by the downlink)
- ``/fpa/predicted``  the quickened state: predicted gamma at now + uplink
- ``/fpa/truth``      (simulation only) the vehicle's true gamma, undelayed
- ``/ny/delayed``, ``/ny/predicted``, ``/ny/truth``   incremental normal load n_y - 1
- ``/ctrl/s``, ``/ctrl/lambda_hat``, ``/ctrl/n_yc``    controller internals; n_yc is total g
- ``/link/uplink_s``, ``/link/downlink_s``, ``/link/telemetry_age_s``, ``/link/loss``
- ``/events``         text log: failsafe, link lost/regained, mode changes
- ``/hud/...``        the pilot's HUD (2D, view degrees; geometry in ``hud_geometry``):
  ``horizon``, ``ladder``, ``fpm/delayed``, ``fpm/quickened``, ``command``, ``tapes``
  (airspeed, altitude), ``g/n_y``, ``g/n_yc``, ``labels``, ``badge`` (link), ``banner``
- ``/world/...``      the 3D view (ENU metres): ``track`` (received), ``predicted/now``,
  ``predicted/path``, ``vehicle/predicted`` and ``vehicle/delayed`` (a ghost), ``reference``

All series are on the ``gcs_time`` timeline (station clock, seconds), which is what the
pilot sees.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from rps_gcs.display import hud_geometry as hg

TIMELINE = "gcs_time"
DEG = 180.0 / math.pi

STYLES: dict[str, dict] = {
    "fpa/ref": dict(kind="line", color=(200, 200, 200), width=1.5, name="γ_ref (pilot)"),
    "fpa/delayed": dict(kind="points", color=(255, 140, 0), width=2.0, name="γ telemetry (delayed)"),
    "fpa/predicted": dict(kind="line", color=(0, 200, 255), width=3.0, name="γ predicted (quickened)"),
    "fpa/truth": dict(kind="line", color=(120, 220, 120), width=1.0, name="γ true (sim only)"),
    "ny/delayed": dict(kind="points", color=(255, 140, 0), width=2.0, name="Δn_y telemetry (delayed)"),
    "ny/predicted": dict(kind="line", color=(0, 200, 255), width=3.0, name="Δn_y predicted"),
    "ny/truth": dict(kind="line", color=(120, 220, 120), width=1.0, name="Δn_y true (sim only)"),
    "ctrl/s": dict(kind="line", color=(230, 90, 200), width=1.5, name="sliding surface s"),
    "ctrl/lambda_hat": dict(kind="line", color=(250, 220, 60), width=1.5, name="λ̂ [s]"),
    "ctrl/n_yc": dict(kind="line", color=(255, 80, 80), width=1.5, name="n_yc [g]"),
    "link/uplink_s": dict(kind="line", color=(100, 160, 255), width=1.5, name="uplink delay [s]"),
    "link/downlink_s": dict(kind="line", color=(255, 160, 100), width=1.5, name="downlink delay [s]"),
    "link/telemetry_age_s": dict(kind="line", color=(200, 200, 200), width=1.0, name="telemetry age [s]"),
    "link/loss": dict(kind="line", color=(255, 60, 60), width=1.0, name="loss fraction"),
}


def _rerun_binary() -> str:
    """The viewer binary itself (the ``rerun`` console script is a wrapper that would survive
    a terminate as an orphaned child)."""
    try:
        import rerun_cli

        exe = Path(rerun_cli.__file__).parent / "rerun"
        if exe.exists():
            return str(exe)
    except ImportError:
        pass
    return str(Path(sys.executable).parent / "rerun")


LAYOUTS = ("pilot", "engineer", "both")


def blueprint(window_s: float = 20.0, layout: str = "both") -> rrb.Blueprint:
    """The quickened-display layout, a pure function of the visible window and the layout:
    ``pilot`` (the HUD beside the 3D view), ``engineer`` (the time-series panels) or ``both``
    (HUD largest, the 3D view under it, the panels to the right)."""
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    hud = rrb.Spatial2DView(name="HUD: delayed ○ and quickened ◇ flight-path markers", origin="/hud",
                            background=(8, 12, 16),
                            visual_bounds=rrb.VisualBounds2D(x_range=hg.CANVAS_X, y_range=hg.CANVAS_Y))
    world = rrb.Spatial3DView(name="3D: track, predicted path, vehicle (predicted) and ghost (delayed)",
                              origin="/world", background=(8, 12, 16),
                              eye_controls=rrb.EyeControls3D(kind="Orbital",
                                                             tracking_entity="/world/vehicle/predicted"))
    panels = _engineering(window_s)
    if layout == "pilot":
        root = rrb.Horizontal(hud, world, column_shares=[3, 2])
    elif layout == "engineer":
        root = panels
    else:
        root = rrb.Horizontal(rrb.Vertical(hud, world, row_shares=[3, 2]), panels, column_shares=[3, 2])
    return rrb.Blueprint(root, rrb.TimePanel(timeline=TIMELINE, state="collapsed"), collapse_panels=True)


def _engineering(window_s: float) -> rrb.Vertical:
    window = rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.cursor_relative(seconds=-window_s),
                                  end=rrb.TimeRangeBoundary.cursor_relative())
    legend = rrb.PlotLegend(corner="LeftTop")
    return rrb.Vertical(
        rrb.TimeSeriesView(name="Flight-path angle γ [deg]: reference, delayed, predicted", origin="/fpa",
                           time_ranges=[window], plot_legend=legend),
        rrb.TimeSeriesView(name="Normal load Δn_y [g]", origin="/ny", time_ranges=[window], plot_legend=legend),
        rrb.Horizontal(
            rrb.TimeSeriesView(name="Sliding surface s", origin="/ctrl/s", time_ranges=[window]),
            rrb.TimeSeriesView(name="λ̂ [s]", origin="/ctrl/lambda_hat", time_ranges=[window]),
            rrb.TimeSeriesView(name="Command n_yc [g]", origin="/ctrl/n_yc", time_ranges=[window]),
        ),
        rrb.Horizontal(
            rrb.TimeSeriesView(name="Link [s]", origin="/link", time_ranges=[window], plot_legend=legend),
            rrb.TextLogView(name="Events", origin="/events"),
        ),
        row_shares=[3, 2, 1.5, 1.5],
    )


class Display:
    """One recording per run, always teed to ``rrd_path``; optionally a live viewer."""

    def __init__(self, rrd_path: str | Path, application_id: str = "rps", recording_id: str | None = None,
                 viewer: str = "none", memory_limit: str = "1GB", web_port: int = 9090, grpc_port: int = 9876,
                 write_footer: bool = True, layout: str = "both"):
        """``write_footer=False`` for long live sessions: the footer's chunk manifest is held in
        memory until close and grows with every chunk (≈ 50 KiB/s at our logging rate,
        measured); without it readers scan the file, which a SIGKILL leaves that way anyway.
        ``layout``: the blueprint (pilot, engineer or both)."""
        if viewer not in ("none", "spawn", "web"):
            raise ValueError(f"viewer must be none, spawn or web, got {viewer!r}")
        self.rrd_path = Path(rrd_path)
        self.rrd_path.parent.mkdir(parents=True, exist_ok=True)
        # chunk batching: 50 ms keeps a live viewer current; a file alone takes 250 ms chunks
        # (each chunk carries ~1 KB of schema: at 50 ms the file grew ~1 GB/h, measured). 1 s
        # chunks would halve the file with the HUD on, but raised rps-gcs's memory slope in the
        # one-minute soak from 14 to 52 KiB/s (docs/performance.md); RPS_RRD_FLUSH_S is for benches
        flush_s = 0.05 if viewer != "none" else float(os.environ.get("RPS_RRD_FLUSH_S", "0.25"))
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id,
                                      batcher_config=rr.ChunkBatcherConfig(flush_tick=flush_s))
        bp = blueprint(layout=layout)
        sinks: list = [rr.FileSink(str(self.rrd_path), write_footer=write_footer)]
        self._server = None
        if viewer == "spawn":  # the native viewer, with a memory limit so a long flight cannot eat the host
            self.rec.spawn(port=grpc_port, memory_limit=memory_limit, connect=False)
            sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{grpc_port}/proxy"))
        elif viewer == "web":
            # The SDK's serve_grpc/serve_web_viewer bind 0.0.0.0; the CLI takes --bind, so the
            # web viewer and its gRPC server are a child process on 127.0.0.1 only.
            self._server = subprocess.Popen(
                [_rerun_binary(), "--serve-web", "--bind", "127.0.0.1",
                 "--port", str(grpc_port), "--web-viewer-port", str(web_port),
                 "--server-memory-limit", memory_limit], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True)  # a terminal's Ctrl-C stops the station, which closes the viewer last
            sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{grpc_port}/proxy"))
            self.web_url = (f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}"
                            "%2Fproxy")
        self.rec.set_sinks(*sinks)
        self.rec.send_blueprint(bp)
        self._log_styles()
        self._log_hud_static()
        self._track = hg.Track()
        self.closed = False

    def _log_styles(self) -> None:
        for path, st in STYLES.items():
            if st["kind"] == "points":
                arch = rr.SeriesPoints(colors=[st["color"]], markers="circle", marker_sizes=[st["width"]],
                                       names=st["name"])
            else:
                arch = rr.SeriesLines(colors=[st["color"]], widths=[st["width"]], names=st["name"])
            self.rec.log(path, arch, static=True)

    def log_scalars(self, t_s: float, values: Mapping[str, float]) -> None:
        """Live logging: one instant, several entities (NaN values are skipped)."""
        self.rec.set_time(TIMELINE, duration=t_s)
        for path, v in values.items():
            if v is not None and math.isfinite(v):
                self.rec.log(path, rr.Scalars(v))

    # ---- the pilot's HUD and the 3D view ------------------------------------------------
    def _log_hud_static(self) -> None:
        strips, colors, pos, txt = hg.hud_static()
        rec = self.rec
        rec.log("hud/frame", rr.LineStrips2D(strips, colors=colors, radii=0.08, draw_order=1.0), static=True)
        rec.log("hud/frame/labels", rr.Points2D(pos, labels=txt, radii=0.0, colors=[hg.GREY], show_labels=True),
                static=True)
        for name, (color, radius, order) in hg.HUD_STYLES.items():
            rec.log(f"hud/{name}", rr.LineStrips2D.from_fields(colors=[color], radii=[radius], draw_order=order),
                    static=True)
        rec.log("hud/labels", rr.Points2D.from_fields(colors=[hg.WHITE], radii=[0.0], show_labels=True), static=True)
        for name, y in (("badge", hg.CANVAS_Y[0] + 1.8), ("banner", 9.0)):
            rec.log(f"hud/{name}", rr.Points2D.from_fields(positions=[[0.0, y]], radii=[0.0], show_labels=True),
                    static=True)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for name, color in (("predicted", hg.QUICKENED_COLOR), ("delayed", (140, 140, 140))):
            rec.log(f"world/vehicle/{name}/shape", rr.LineStrips3D(hg.aircraft_outline(), colors=[color], radii=3.0),
                    static=True)
        for name, color, radius in (("track", hg.DELAYED_COLOR, 3.0), ("predicted/path", hg.QUICKENED_COLOR, 4.0),
                                    ("reference", hg.COMMAND_COLOR, 2.0)):
            rec.log(f"world/{name}", rr.LineStrips3D.from_fields(colors=[color], radii=[radius]), static=True)
        rec.log("world/predicted/now", rr.Points3D.from_fields(colors=[hg.QUICKENED_COLOR], radii=[12.0]), static=True)

    def _hud_rows(self, f: "hg.HudFrame") -> list[tuple[str, object]]:
        """(entity, value) of every row one HUD frame logs: 11 HUD entities, and 5-6 in the 3D
        view when the frame has a position (the track only when a point is due)."""
        sc = hg.hud_scene(f)
        rows: list[tuple[str, object]] = [(f"hud/{name}", np.asarray(segs, dtype=float).reshape(-1, 2, 2))
                                          for name, segs in sc.strips.items()]
        rows += [("hud/labels", (np.asarray(sc.label_positions, dtype=float).reshape(-1, 2), sc.label_texts)),
                 ("hud/badge", (sc.badge.text, sc.badge.color)),
                 ("hud/banner", sc.banner if sc.banner is not None else ("", hg.GREY))]
        w = hg.world_scene(f)
        if w is None:
            return rows
        if self._track.add(f.t_s, f.position_enu_m):
            rows.append(("world/track", self._track.points()))
        rows += [("world/predicted/path", np.asarray(w.predicted_path, dtype=float)),
                 ("world/predicted/now", np.asarray(w.predicted_now, dtype=float)),
                 ("world/reference", np.asarray(w.reference_path, dtype=float)),
                 ("world/vehicle/predicted", w.predicted_pose), ("world/vehicle/delayed", w.delayed_pose)]
        return rows

    def log_hud(self, f: "hg.HudFrame") -> None:
        """One HUD frame and the 3D view at ``f.t_s``: geometry and text only (the styles are
        static)."""
        self.rec.set_time(TIMELINE, duration=f.t_s)
        for entity, value in self._hud_rows(f):
            self.rec.log(entity, _hud_archetype(entity, value))

    def log_hud_series(self, frames: Sequence["hg.HudFrame"]) -> None:
        """log_hud of every frame (in time order), as one send_columns call per entity: the same
        rows in the recording, without an archetype and a log call per frame and entity (a
        lockstep simulation's 500 frames took ~3.5 s of log calls)."""
        series: dict[str, tuple[list[float], list]] = {}
        for f in frames:
            for entity, value in self._hud_rows(f):
                ts, vs = series.setdefault(entity, ([], []))
                ts.append(f.t_s)
                vs.append(value)
        for entity, (ts, vs) in series.items():
            self.rec.send_columns(entity, indexes=[_time_column(ts)], columns=_hud_columns(entity, vs))

    def log_event(self, t_s: float, text: str, level: str = "INFO") -> None:
        self.rec.set_time(TIMELINE, duration=t_s)
        self.rec.log("events", rr.TextLog(text, level=level))

    def log_columns(self, path: str, t_s: Sequence[float] | np.ndarray, values: Sequence[float] | np.ndarray) -> None:
        """Bulk logging of a whole series (the lockstep simulation): one send_columns call."""
        t = np.asarray(t_s, dtype=float)
        v = np.asarray(values, dtype=float)
        keep = np.isfinite(v)
        if not keep.any():
            return
        self.rec.send_columns(path, indexes=[_time_column(t[keep])], columns=rr.Scalars.columns(scalars=v[keep]))

    def flush(self) -> None:
        self.rec.flush(timeout_sec=5.0)

    def close(self) -> None:
        if not self.closed:
            self.rec.flush(timeout_sec=10.0)
            self.rec.disconnect()
            self.closed = True
            if self._server is not None:
                self._server.terminate()
                try:
                    self._server.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    self._server.kill()

    def __enter__(self) -> "Display":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _time_column(t_s) -> rr.TimeColumn:
    """The station's timeline at times t_s [s], in nanoseconds rounded as set_time rounds them
    (TimeColumn truncates float seconds: 8.2 s would sit 1 ns before the frame logged live at 8.2 s)."""
    ns = np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=ns.astype("timedelta64[ns]"))


def _hud_archetype(entity: str, value):
    """What log_hud logs at ``entity`` for one row of Display._hud_rows."""
    if entity == "hud/labels":
        return rr.Points2D.from_fields(positions=value[0], labels=value[1])
    if entity in ("hud/badge", "hud/banner"):
        return rr.Points2D.from_fields(labels=[value[0]], colors=[value[1]])
    if entity.startswith("hud/"):
        return rr.LineStrips2D.from_fields(strips=value)
    if entity == "world/predicted/now":
        return rr.Points3D.from_fields(positions=[value])
    if entity.startswith("world/vehicle/"):
        return rr.Transform3D(translation=value[0], quaternion=value[1])
    return rr.LineStrips3D.from_fields(strips=[value])  # the track, the predicted path, the reference


def _hud_columns(entity: str, values: list) -> rr.ComponentColumnList:
    """The columns of ``values`` (rows of Display._hud_rows, one a frame) for ``entity``: the
    components _hud_archetype gives, row by row."""
    if entity == "hud/labels":
        pos = [p for p, _ in values]
        return rr.Points2D.columns(positions=np.concatenate(pos), labels=[t for _, texts in values for t in texts]
                                   ).partition([len(p) for p in pos])
    if entity in ("hud/badge", "hud/banner"):
        return rr.Points2D.columns(labels=[t for t, _ in values], colors=[c for _, c in values])
    if entity.startswith("hud/"):
        return rr.LineStrips2D.columns(strips=np.concatenate(values)).partition([len(v) for v in values])
    if entity == "world/predicted/now":
        return rr.Points3D.columns(positions=np.stack(values))
    if entity.startswith("world/vehicle/"):
        return rr.Transform3D.columns(translation=np.stack([np.asarray(p, dtype=float) for p, _ in values]),
                                      quaternion=np.stack([np.asarray(q, dtype=float) for _, q in values]))
    return rr.LineStrips3D.columns(strips=values)  # the track, the predicted path, the reference: a strip a row


def read_series(rrd_path: str | Path, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, values) of one scalar entity from a recording, sorted by time (for tests/tools)."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    chunks = list(RrdReader(str(rrd_path)).stream().filter(content=entity, is_static=False))
    if not chunks:
        return np.array([]), np.array([])
    tbl = pa.Table.from_batches([c.to_record_batch() for c in chunks])
    t = tbl.column(TIMELINE).combine_chunks()
    t_s = np.asarray(t.cast(pa.int64()).to_numpy(zero_copy_only=False), dtype=float) * 1e-9
    v = np.asarray(tbl.column("Scalars:scalars").combine_chunks().flatten(), dtype=float)
    # two rows at one station time (two ticks on one grid point) keep the order they were logged
    # in, whatever the chunk layout (a recording rewritten with its footer is re-chunked)
    logged = tbl.column("log_time").combine_chunks().cast(pa.int64()).to_numpy(zero_copy_only=False) \
        if "log_time" in tbl.column_names else np.zeros(len(t_s))
    order = np.lexsort((logged, t_s))
    return t_s[order], v[order]


def read_strips2d(rrd_path: str | Path, entity: str) -> tuple[np.ndarray, list[np.ndarray]]:
    """(t_s, per row the 2D segments (n, 2, 2)) of a LineStrips2D entity drawn as two-point
    strips (the HUD's), sorted by time (for tests/tools)."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    chunks = list(RrdReader(str(rrd_path)).stream().filter(content=entity, is_static=False))
    if not chunks:
        return np.array([]), []
    tbl = pa.Table.from_batches([c.to_record_batch() for c in chunks])
    t_s = np.asarray(tbl.column(TIMELINE).combine_chunks().cast(pa.int64()).to_numpy(zero_copy_only=False),
                     dtype=float) * 1e-9
    rows = [np.asarray(r, dtype=float).reshape(-1, 2, 2) if r else np.zeros((0, 2, 2))
            for r in tbl.column("LineStrips2D:strips").combine_chunks().to_pylist()]
    order = np.argsort(t_s, kind="stable")
    return t_s[order], [rows[i] for i in order]
