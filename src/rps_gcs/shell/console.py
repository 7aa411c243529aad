"""The terminal: event lines as they happen and one status line a second (mode, link, γ, γ_ref,
n_yc, λ̂, failsafe). On a terminal the status line stays at the bottom (rich's Live) and the
events scroll above it; otherwise (a pipe, a log file, a test) both are plain lines."""

from __future__ import annotations

import math
import sys
from typing import TextIO

from rps_gcs.status import Status

DEG = 180.0 / math.pi


def _num(v: float, fmt: str, unit: str = "") -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:{fmt}}{unit}"


def status_line(st: Status, waiting_on: str = "") -> str:
    """One status line (pure): what a pilot glances at once a second."""
    if not st.heard:
        return f"t {st.t_s:6.1f} s | waiting for a vehicle{' on ' + waiting_on if waiting_on else ''}"
    return (f"t {st.t_s:6.1f} s | {st.mode} ({st.phase.lower()}) | RTT {_num(st.rtt_s, '.2f', ' s')} "
            f"loss {_num(st.loss * 100 if math.isfinite(st.loss) else math.nan, '.0f', '%')} | "
            f"γ {_num(st.gamma_rad * DEG, '+.2f', '°')} γ_ref {_num(st.gamma_ref_rad * DEG, '+.2f', '°')} | "
            f"n_yc {_num(st.n_yc_g, '.2f', ' g')} | λ̂ {_num(st.lambda_hat, '.3f')} | "
            f"age {_num(st.sample_age_s, '.2f', ' s')} | failsafe {'YES' if st.failsafe else 'no'}"
            + "".join(f" | {a.upper()}" for a in st.alerts)
            + (f" | waiting for {st.waiting_for}" if st.waiting_for else ""))


class Console:
    """Where the station's lines go. ``live=None``: rich's live line when ``stream`` is a terminal."""

    def __init__(self, stream: TextIO | None = None, live: bool | None = None, waiting_on: str = ""):
        self.stream = stream or sys.stdout
        self.waiting_on = waiting_on
        self._live = None
        self._rich = None
        if live is None:
            live = bool(getattr(self.stream, "isatty", lambda: False)())
        if live:
            from rich.console import Console as RichConsole
            from rich.live import Live
            from rich.text import Text

            self._rich = RichConsole(file=self.stream, highlight=False)
            self._text = Text
            self._live = Live(Text(""), console=self._rich, auto_refresh=False, transient=True)
            self._live.start()

    def event(self, line: str) -> None:
        if self._live is not None:
            self._live.console.print(self._text(line))
            self._live.refresh()
        else:
            print(line, file=self.stream, flush=True)

    def status(self, st: Status) -> None:
        line = status_line(st, self.waiting_on)
        if self._live is not None:
            self._live.update(self._text(line, style="bold"), refresh=True)
        else:
            print(f"status: {line}", file=self.stream, flush=True)

    def close(self) -> None:
        if self._live is not None:
            self._live.stop()
            self._live = None
