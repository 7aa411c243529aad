"""Everything the station writes: the event log (console, display and summary), the tlog, the
Rerun display and summary.json. Called after the command is out, never in its way: a write that
fails (a full disk, a removed directory) is counted and said once, and the station keeps
flying without that output."""

from __future__ import annotations

import json
import os
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Callable, Mapping

from rps_gcs.display.footer import add_footer
from rps_gcs.display.rerun_display import Display
from rps_gcs.events import EventLog
from rps_gcs.preflight import rerun_executable
from rps_gcs.shell.console import Console
from rps_gcs.tlog import TlogWriter

SUMMARY_RESERVE_BYTES = 512 << 10


def reserve_space(path: Path, size_bytes: int = SUMMARY_RESERVE_BYTES) -> bool:
    """Allocate ``size_bytes`` for ``path`` now, so that writing it at the end of a flight
    does not need free space (the disk may be full by then). False when that is not possible.
    Whatever is at ``path`` (last run's file, a planted symlink) is removed first and the file
    made afresh (O_EXCL | O_NOFOLLOW): the reservation never writes through a link (issue 28)."""
    try:
        path.unlink(missing_ok=True)  # unlinking a symlink removes the link, not its target
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o644)
        try:
            os.posix_fallocate(fd, 0, size_bytes)
        finally:
            os.close(fd)
        return True
    except (OSError, AttributeError):  # no room now, or no fallocate on this platform
        try:
            path.unlink()
        except OSError:
            pass
        return False


def write_json_atomic(path: Path, obj) -> None:
    """Write ``obj`` as JSON to a temporary file beside ``path`` (into the space
    ``reserve_space`` set aside for it, if it did), then rename it over ``path``: a reader
    never sees a half-written file, and a full disk costs no summary that fits. Raises OSError
    (``UnsafePath`` when the temporary file is a symlink: it is never written through)."""
    from rps_gcs.safe_files import open_for_write

    tmp = path.with_name(path.name + ".tmp")
    data = (json.dumps(obj, indent=2) + "\n").encode()
    try:
        fd = open_for_write(tmp, truncate=False)  # no O_TRUNC: keep the reserved blocks; O_NOFOLLOW
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.ftruncate(fd, len(data))
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


class Outputs:
    def __init__(self, out_dir: Path, display_cfg, viewer: str | None, now: Callable[[], float],
                 name: str = "rps-gcs", console: Console | None = None):
        self.out = Path(out_dir)
        self.now = now  # station time of an event
        self.out.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.console = console or Console()
        self.events: list[dict] = []
        self.event_log = EventLog(self.events)  # coalesced and capped
        self.errors: dict[str, int] = {}  # file write failures by output
        self.tlog = TlogWriter(self.out / "gcs.tlog")
        d = display_cfg
        self.display = Display(self.out / "run.rrd", application_id=name, viewer=viewer or d.viewer,
                               memory_limit=d.memory_limit, web_port=d.web_port, grpc_port=d.grpc_port,
                               write_footer=False, layout=d.layout, live_hud_rate_hz=d.hud_rate_hz,
                               record_hud_rate_hz=d.record_hud_rate_hz)
        reserve_space(self.out / "summary.json.tmp")
        self._flusher = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"{name}-flush")
        self._flush_job: Future | None = None
        if getattr(self.display, "web_url", None):  # the whole URL: the bare port opens an empty viewer
            self.event(f"web viewer: {self.display.web_url}")

    def event(self, text: str, level: str = "INFO", key: str | None = None) -> None:
        """Log, display and print one event; the same ``key`` (default: the text) again within
        a few seconds is only counted on the first entry (rps_gcs.events)."""
        t_s = self.now()
        if self.event_log.add(t_s, text, level, key) is None:
            return
        self.display.log_event(t_s, text, level)
        self.console.event(f"[{self.name} {t_s:8.3f}] {level}: {text}")

    def status(self, status) -> None:
        """The once-a-second status line (rps_gcs.status.Status)."""
        self.console.status(status)

    def frames(self, frames: list[bytes]) -> None:
        """Frames sent or received, into the tlog."""
        try:
            self.tlog.write(time.time(), frames)
        except OSError as exc:
            self._failed("gcs.tlog", exc)

    def scalars(self, t_s: float, values: Mapping[str, float]) -> None:
        self.display.log_scalars(t_s, values)

    def hud(self, frame) -> None:
        """One HUD / 3D-view frame (rps_gcs.display.hud_geometry.HudFrame)."""
        try:
            self.display.log_hud(frame)
        except (OSError, RuntimeError) as exc:
            self._failed("run.rrd", exc)

    def flush(self) -> None:
        """Flush the recording without waiting for it. The wait is for Rerun's writer thread:
        on a loaded host that thread (normal priority) is starved, and the wait held the control
        loop 6-130 ms even in the real-time mode. It runs on a worker thread (the flush releases
        the GIL), one at a time; an unexpected error of the last one is raised here, in the loop."""
        job = self._flush_job
        if job is not None and not job.done():
            return
        self._flush_job = self._flusher.submit(self._flush_recording)
        if job is not None:
            job.result()

    def _flush_recording(self) -> None:
        try:
            self.display.flush()
        except (OSError, RuntimeError) as exc:  # rerun: "File-writer thread shut down prematurely"
            self._failed("run.rrd", exc)

    def _failed(self, what: str, exc: Exception) -> None:
        n = self.errors[what] = self.errors.get(what, 0) + 1
        if n == 1:
            why = getattr(exc, "strerror", None) or exc
            self.event(f"{what}: write failed ({why}); commanding continues without it", "ERROR")

    def abandon(self) -> None:
        """The run never started (a pipe could not be opened): close what was opened, write no summary."""
        self._flusher.shutdown(wait=True)
        self.tlog.close()
        self.console.close()
        try:
            self.display.close()
        except (OSError, RuntimeError):
            pass

    def close(self, summary: dict) -> None:
        """The end of the run: the tlog closed, summary.json written, the recording closed."""
        self._flusher.shutdown(wait=True)
        self.tlog.close()
        self.console.close()
        try:
            write_json_atomic(self.out / "summary.json", summary)
        except OSError as exc:  # the flight is over; say so (the caller still has the summary)
            print(f"{self.name}: {self.out / 'summary.json'}: not written: {exc.strerror or exc}", flush=True)
        try:
            self.display.close()
        except (OSError, RuntimeError) as exc:  # e.g. the live viewer went first; the file may be whole
            self._failed("run.rrd", exc)
        self._footer()

    def _footer(self) -> None:
        """run.rrd gets its footer now that the run is over (rps_gcs.display.footer: written live,
        it would grow the station's memory for the whole flight)."""
        rrd, exe = self.out / "run.rrd", rerun_executable()
        if exe is None or not rrd.is_file() or rrd.stat().st_size == 0:
            return
        why = add_footer(rrd, exe)
        if why is not None:
            print(f"{self.name}: {rrd}: no footer written ({why}); readers scan it instead", flush=True)
