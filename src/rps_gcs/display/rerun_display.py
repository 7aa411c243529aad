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

import atexit
import dataclasses
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from rps_gcs.display import hud_geometry as hg
from rps_gcs.display.pace import LivePace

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


LAYOUTS = ("pilot", "hud", "engineer", "both")


def blueprint(window_s: float = 20.0, layout: str = "both") -> rrb.Blueprint:
    """The quickened-display layout, a pure function of the visible window and the layout:
    ``pilot`` (the HUD beside the 3D view), ``hud`` (the HUD alone: the lightest picture for a
    browser that renders in software, docs/performance.md), ``engineer`` (the time-series
    panels) or ``both`` (HUD largest, the 3D view under it, the panels to the right)."""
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
    elif layout == "hud":
        root = hud
    elif layout == "engineer":
        root = panels
    else:
        root = rrb.Horizontal(rrb.Vertical(hud, world, row_shares=[3, 2]), panels, column_shares=[3, 2])
    # "following": the time cursor stays on the newest data. Without it a browser that came up
    # late (minutes, on a loaded machine) played the flight from take-off at 1x: its picture was
    # as old as the browser was late, for good (bench/hud_lag.py, docs/performance.md)
    return rrb.Blueprint(root, rrb.TimePanel(timeline=TIMELINE, state="collapsed", play_state="following"),
                         collapse_panels=True)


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


# How the bytes and the chunks are spent (docs/performance.md, "The pilot's picture"): every
# chunk carries ~1 KB of schema per entity, so the recording's scalars (10 entities at the
# control rate) are held and written as one column per entity every FILE_SCALARS_S of station
# time (what a SIGKILL can lose of them: a killed station's last seconds are the ones wanted,
# so 2 s, though 10 s would make the file smaller), its HUD frames every FILE_HUD_S; the
# live stream's scalars every LIVE_COLUMNS_S (the plots stay current, the viewer takes a chunk
# per entity, not a row).
FILE_SCALARS_S = 2.0
FILE_HUD_S = 10.0
LIVE_COLUMNS_S = 0.25
FILE_FLUSH_S = 1.0  # the batcher of what is still logged row by row (events, static data)
LIVE_FLUSH_S = 0.05  # the live stream: a frame reaches the server within this
LIVE_WORLD_EVERY_S = 0.5  # the 3D view live: 2 Hz shows where the vehicle goes
LIVE_DRAIN_TIMEOUT_S = 2.0  # the once-a-second drain of the live stream, timed (LivePace)


class _Columns:
    """Rows held per entity, handed out as columns once ``every_s`` of station time has passed
    since the first one held: (entity, times, values) in the order they came."""

    def __init__(self, every_s: float):
        self.every_s = every_s
        self.rows: dict[str, tuple[list[float], list]] = {}
        self.first_s: float | None = None

    def add(self, t_s: float, entity: str, value) -> None:
        ts, vs = self.rows.setdefault(entity, ([], []))
        ts.append(t_s)
        vs.append(value)
        if self.first_s is None:
            self.first_s = t_s

    def due(self, t_s: float) -> bool:
        return self.first_s is not None and t_s - self.first_s >= self.every_s

    def take(self) -> dict[str, tuple[list[float], list]]:
        rows, self.rows, self.first_s = self.rows, {}, None
        return rows


class ViewerServer:
    """``rerun --serve-web`` on 127.0.0.1 as a child that never outlives the station: stopped by
    close() (every orderly exit: Ctrl-C, SIGTERM, the end of the run, an error the run unwinds
    through), by an atexit hook (an exception out of the process before close), and killed by the
    kernel when the station dies unannounced (SIGKILL, a crash: Linux's parent-death signal).
    The SDK's serve_grpc/serve_web_viewer bind 0.0.0.0; the CLI takes --bind."""

    def __init__(self, web_port: int, grpc_port: int, memory_limit: str):
        self.proc = subprocess.Popen(
            [_rerun_binary(), "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc_port),
             "--web-viewer-port", str(web_port), "--server-memory-limit", memory_limit,
             "--newest-first"],  # a browser opened late draws the picture of now first, not the take-off
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True,  # a terminal's Ctrl-C stops the station, which closes the viewer last
            preexec_fn=_die_with_parent(os.getpid()))
        atexit.register(self.stop)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self):
        return self.proc.poll()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Terminate, then kill after ``timeout_s`` (a stopped or wedged server takes no SIGTERM)."""
        atexit.unregister(self.stop)
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=timeout_s)


def _die_with_parent(parent_pid: int):
    """The child's pre-exec step: ask Linux for SIGKILL when the station dies (PR_SET_PDEATHSIG,
    kept across exec), then check that it is not dead already (the race between fork and prctl).
    Elsewhere (no prctl) close() and atexit are what stop the server."""
    def arm() -> None:
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            return
        if os.getppid() != parent_pid:
            os._exit(1)
    return arm if sys.platform.startswith("linux") else None


class Display:
    """One recording per run, written to ``rrd_path``; optionally a live viewer, fed by a stream
    of its own: what the viewer needs to draw now (the HUD at the pace the station keeps up with,
    LivePace; no plots in the pilot layout) is not what the flight-test engineer keeps (every
    scalar at the control rate, the HUD at ``record_hud_rate_hz``)."""

    def __init__(self, rrd_path: str | Path, application_id: str = "rps", recording_id: str | None = None,
                 viewer: str = "none", memory_limit: str = "1GB", web_port: int = 9090, grpc_port: int = 9876,
                 write_footer: bool = True, layout: str = "both", live_hud_rate_hz: float = 25.0,
                 record_hud_rate_hz: float | None = None):
        """``write_footer=False`` for long live sessions: the footer's chunk manifest is held in
        memory until close and grows with every chunk; without it readers scan the file, which a
        SIGKILL leaves that way anyway. ``layout``: the blueprint (pilot, hud, engineer or both).
        ``record_hud_rate_hz``: HUD frames kept in the file per second (None: every one logged)."""
        if viewer not in ("none", "spawn", "web"):
            raise ValueError(f"viewer must be none, spawn or web, got {viewer!r}")
        self.rrd_path = Path(rrd_path)
        self.rrd_path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id,
                                      batcher_config=rr.ChunkBatcherConfig(flush_tick=FILE_FLUSH_S))
        self.rec.set_sinks(rr.FileSink(str(self.rrd_path), write_footer=write_footer))
        self.live, self._server = self._live_stream(application_id, viewer, memory_limit, web_port, grpc_port)
        self.pace = LivePace(live_hud_rate_hz if self.live is not None else 0.0)
        self.record_every_s = 0.0 if record_hud_rate_hz is None else (
            1.0 / record_hud_rate_hz if record_hud_rate_hz > 0 else math.inf)
        self._next_record_s = 0.0 if math.isfinite(self.record_every_s) else math.inf  # 0 Hz: none kept
        self._next_world_s = 0.0
        self._live_scalars = self.live is not None and layout not in ("pilot", "hud")  # these draw no plots
        self._live_world = layout not in ("hud", "engineer")  # these draw no 3D view
        self._scalars, self._scalars_live = _Columns(FILE_SCALARS_S), _Columns(LIVE_COLUMNS_S)
        self._hud_held = _Columns(FILE_HUD_S)
        self._last_t_s = 0.0
        bp = blueprint(layout=layout)
        for rec in self._streams():
            rec.send_blueprint(bp)
            _log_styles(rec)
            _log_hud_static(rec)
        self._track = hg.Track()
        self.closed = False

    def _live_stream(self, application_id: str, viewer: str, memory_limit: str, web_port: int, grpc_port: int):
        """The viewer's own stream (same recording id as the file), and the web server if any."""
        if viewer == "none":
            return None, None
        live = rr.RecordingStream(application_id, recording_id=self.rec.get_recording_id(),
                                  batcher_config=rr.ChunkBatcherConfig(flush_tick=LIVE_FLUSH_S))
        server = None
        if viewer == "spawn":  # the native viewer, with a memory limit so a long flight cannot eat the host
            live.spawn(port=grpc_port, memory_limit=memory_limit, connect=False)
        else:
            server = ViewerServer(web_port, grpc_port, memory_limit)
            self.web_url = (f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}"
                            "%2Fproxy")
        live.set_sinks(rr.GrpcSink(f"rerun+http://127.0.0.1:{grpc_port}/proxy"))
        return live, server

    def _streams(self) -> list:
        return [self.rec] if self.live is None else [self.rec, self.live]

    def log_scalars(self, t_s: float, values: Mapping[str, float]) -> None:
        """Live logging: one instant, several entities (NaN values are skipped). Held, and
        written as columns (FILE_SCALARS_S, LIVE_COLUMNS_S)."""
        for path, v in values.items():
            if v is not None and math.isfinite(v):
                self._scalars.add(t_s, path, float(v))
                if self._live_scalars:
                    self._scalars_live.add(t_s, path, float(v))
        if self._scalars.due(t_s):
            self._send_scalars(self.rec, self._scalars.take())
        if self._scalars_live.due(t_s):
            self._send_scalars(self.live, self._scalars_live.take())

    @staticmethod
    def _send_scalars(rec, rows: dict[str, tuple[list[float], list]]) -> None:
        for path, (ts, vs) in rows.items():
            rec.send_columns(path, indexes=[_time_column(ts)], columns=rr.Scalars.columns(scalars=np.asarray(vs)))

    # ---- the pilot's HUD and the 3D view ------------------------------------------------
    def _hud_rows(self, f: "hg.HudFrame") -> list[tuple[str, object]]:
        """(entity, value) of every row one HUD frame logs: 12 HUD entities, and 5-6 in the 3D
        view when the frame has a position (the track only when a point is due)."""
        sc = hg.hud_scene(f)
        rows: list[tuple[str, object]] = [(f"hud/{name}", np.asarray(segs, dtype=float).reshape(-1, 2, 2))
                                          for name, segs in sc.strips.items()]
        rows += [("hud/labels", (np.asarray(sc.label_positions, dtype=float).reshape(-1, 2), sc.label_texts)),
                 ("hud/badge", (sc.badge.text, sc.badge.color)),
                 ("hud/banner", sc.banner if sc.banner is not None else ("", hg.GREY)),
                 ("hud/alerts", (hg.alert_positions(len(sc.alerts)), sc.alerts))]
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
        """One HUD frame and the 3D view at ``f.t_s``, to the live viewer if one is due (LivePace:
        a frame not due is dropped, never queued) and to the file if one is due there."""
        t0 = time.perf_counter()
        self._last_t_s = f.t_s
        live = self.live is not None and self.pace.due(f.t_s)
        record = f.t_s >= self._next_record_s
        if not (live or record):
            return
        if live:  # the wall clock the picture's age is read against, and what the station knows of its lag
            f = dataclasses.replace(f, wall_s=time.time() if f.wall_s is None else f.wall_s,
                                    alerts=f.alerts + (("display lagging",) if self.pace.lagging else ()))
        rows = self._hud_rows(f)
        if record:
            self._next_record_s = max(self._next_record_s + self.record_every_s, f.t_s) \
                if self.record_every_s > 0 else f.t_s
            for entity, value in rows:
                self._hud_held.add(f.t_s, entity, value)
            if self._hud_held.due(f.t_s):
                self._send_hud(self.rec, self._hud_held.take())
        if live:
            self._log_live(f, rows)
            self.pace.frame_cost(f.t_s, time.perf_counter() - t0)

    def _log_live(self, f: "hg.HudFrame", rows: list[tuple[str, object]]) -> None:
        """The live frame as three HUD entities (every line, every text, the timecode) instead of
        the recording's twelve: the viewer takes a chunk per entity and frame, and a browser's
        viewer spent its time on chunks, not pixels (docs/performance.md); the 3D view every
        LIVE_WORLD_EVERY_S."""
        world = self._live_world and f.t_s >= self._next_world_s
        if world:
            self._next_world_s = f.t_s + LIVE_WORLD_EVERY_S
        live = self.live
        live.set_time(TIMELINE, duration=f.t_s)
        strips, colors, radii, pos, texts, text_colors = _live_hud(rows)
        live.log("hud/live/lines", rr.LineStrips2D.from_fields(strips=strips, colors=colors, radii=radii))
        live.log("hud/live/text", rr.Points2D.from_fields(positions=pos, labels=texts, colors=text_colors))
        live.log("hud/timecode", rr.Points2D.from_fields(colors=hg.timecode_colors(f.wall_s)))
        if world:
            for entity, value in rows:
                if entity.startswith("world/"):
                    live.log(entity, _hud_archetype(entity, value))

    @staticmethod
    def _send_hud(rec, series: dict[str, tuple[list[float], list]]) -> None:
        for entity, (ts, vs) in series.items():
            rec.send_columns(entity, indexes=[_time_column(ts)], columns=_hud_columns(entity, vs))

    def log_hud_series(self, frames: Sequence["hg.HudFrame"]) -> None:
        """log_hud of every frame (in time order), as one send_columns call per entity: the same
        rows in the recording, without an archetype and a log call per frame and entity (a
        lockstep simulation's 500 frames took ~3.5 s of log calls)."""
        held = _Columns(math.inf)
        for f in frames:
            for entity, value in self._hud_rows(f):
                held.add(f.t_s, entity, value)
        self._send_hud(self.rec, held.take())

    def log_event(self, t_s: float, text: str, level: str = "INFO") -> None:
        for rec in self._streams():
            rec.set_time(TIMELINE, duration=t_s)
            rec.log("events", rr.TextLog(text, level=level))

    def log_columns(self, path: str, t_s: Sequence[float] | np.ndarray, values: Sequence[float] | np.ndarray) -> None:
        """Bulk logging of a whole series (the lockstep simulation): one send_columns call."""
        t = np.asarray(t_s, dtype=float)
        v = np.asarray(values, dtype=float)
        keep = np.isfinite(v)
        if not keep.any():
            return
        self.rec.send_columns(path, indexes=[_time_column(t[keep])], columns=rr.Scalars.columns(scalars=v[keep]))

    def flush(self) -> None:
        """The file to disk (an error here is the recording's), then the live stream into the
        viewer's server, timed for LivePace: a slow or timed-out drain is a late picture, not a
        failed write."""
        self.rec.flush(timeout_sec=5.0)
        if self.live is not None:
            t0 = time.monotonic()
            try:
                self.live.flush(timeout_sec=LIVE_DRAIN_TIMEOUT_S)
            except RuntimeError:  # "Flush timed out": the server is behind (or gone)
                pass
            self.pace.drained(self._last_t_s, time.monotonic() - t0)

    def close(self) -> None:
        """What is held written, the file flushed and closed, the live stream given a moment to
        drain, the viewer's server stopped (last, and whatever went wrong before)."""
        if self.closed:
            return
        self.closed = True
        try:
            self._send_scalars(self.rec, self._scalars.take())
            self._send_hud(self.rec, self._hud_held.take())
            self.rec.flush(timeout_sec=10.0)
            self.rec.disconnect()
            if self.live is not None:
                self._send_scalars(self.live, self._scalars_live.take())
                self._disconnect_live()
        finally:
            if self._server is not None:
                self._server.stop()

    def _disconnect_live(self) -> None:
        """The live stream's last frames to the server, bounded: the SDK's disconnect waits for a
        server that takes nothing (a frozen one: measured, it never returned), so it runs aside,
        and the server is stopped under it after LIVE_DRAIN_TIMEOUT_S (the file has every frame)."""
        def drain() -> None:
            try:
                self.live.flush(timeout_sec=LIVE_DRAIN_TIMEOUT_S)
            except RuntimeError:
                pass
            self.live.disconnect()

        worker = threading.Thread(target=drain, name="rps-live-disconnect", daemon=True)
        worker.start()
        worker.join(LIVE_DRAIN_TIMEOUT_S + 1.0)
        if worker.is_alive() and self._server is not None:
            self._server.stop()
            worker.join(LIVE_DRAIN_TIMEOUT_S)

    def __enter__(self) -> "Display":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _log_styles(rec) -> None:
    """The series' names and styles, static."""
    for path, st in STYLES.items():
        if st["kind"] == "points":
            arch = rr.SeriesPoints(colors=[st["color"]], markers="circle", marker_sizes=[st["width"]],
                                   names=st["name"])
        else:
            arch = rr.SeriesLines(colors=[st["color"]], widths=[st["width"]], names=st["name"])
        rec.log(path, arch, static=True)


def _log_hud_static(rec) -> None:
    """What never moves in the HUD and the 3D view, and every moving entity's style, static."""
    strips, colors, pos, txt = hg.hud_static()
    rec.log("hud/frame", rr.LineStrips2D(strips, colors=colors, radii=0.08, draw_order=1.0), static=True)
    rec.log("hud/frame/labels", rr.Points2D(pos, labels=txt, radii=0.0, colors=[hg.GREY], show_labels=True),
            static=True)
    rec.log("hud/timecode", rr.Points2D(hg.timecode_positions(), radii=hg.TIMECODE_RADIUS, draw_order=12.0),
            static=True)
    rec.log("hud/alerts", rr.Points2D.from_fields(colors=[hg.RED], radii=[0.0], show_labels=True), static=True)
    rec.log("hud/live/lines", rr.LineStrips2D.from_fields(draw_order=6.0), static=True)
    rec.log("hud/live/text", rr.Points2D.from_fields(radii=[0.0], show_labels=True, draw_order=13.0), static=True)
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


LIVE_TEXT_AT = {"hud/badge": (0.0, hg.CANVAS_Y[0] + 1.8), "hud/banner": (0.0, 9.0)}


def _live_hud(rows: list[tuple[str, object]]):
    """The HUD rows of one frame (Display._hud_rows) as one set of two-point strips with their
    colours and radii, in draw order, and one set of texts with their places and colours."""
    seg_rows = sorted(((hg.HUD_STYLES[e[4:]], v) for e, v in rows if e[4:] in hg.HUD_STYLES), key=lambda r: r[0][2])
    segs = [v for _, v in seg_rows if len(v)]
    strips = np.concatenate(segs) if segs else np.zeros((0, 2, 2))
    colors = np.array([style[0] for style, v in seg_rows for _ in range(len(v))], dtype=np.uint8).reshape(-1, 3)
    radii = np.array([style[1] for style, v in seg_rows for _ in range(len(v))], dtype=np.float32)
    pos, texts, text_colors = [], [], []
    for entity, value in rows:
        if entity in ("hud/labels", "hud/alerts"):
            pos += list(np.asarray(value[0], dtype=float).reshape(-1, 2))
            texts += list(value[1])
            text_colors += [hg.WHITE if entity == "hud/labels" else hg.RED] * len(value[1])
        elif entity in LIVE_TEXT_AT and value[0]:
            pos.append(LIVE_TEXT_AT[entity])
            texts.append(value[0])
            text_colors.append(value[1])
    return (strips, colors, radii, np.asarray(pos, dtype=float).reshape(-1, 2), texts,
            np.asarray(text_colors, dtype=np.uint8).reshape(-1, 3))


def _time_column(t_s) -> rr.TimeColumn:
    """The station's timeline at times t_s [s], in nanoseconds rounded as set_time rounds them
    (TimeColumn truncates float seconds: 8.2 s would sit 1 ns before the frame logged live at 8.2 s)."""
    ns = np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=ns.astype("timedelta64[ns]"))


def _hud_archetype(entity: str, value):
    """What log_hud logs at ``entity`` for one row of Display._hud_rows."""
    if entity in ("hud/labels", "hud/alerts"):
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
    if entity in ("hud/labels", "hud/alerts"):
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
