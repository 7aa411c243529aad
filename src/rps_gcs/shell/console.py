"""The terminal: event lines as they happen and one status line a second (mode, link, γ, γ_ref,
n_yc, λ̂, failsafe), the same ``status: t ... s | ...`` line wherever it goes.

The status line stays at the bottom of the terminal (rich's Live, rewritten in place) only when
nothing else writes to that terminal: Rerun's Rust logger writes its warnings (gRPC, file sink)
to file descriptor 2 itself, past Python's sys.stderr and past rich, and on a terminal shared
with stderr they landed in the middle of the status line (issue 31). So where stderr is a
terminal every line is a plain line of its own, as in a pipe or a log file; with stderr sent
elsewhere (``2>gcs.err``) the status line stays at the bottom."""

from __future__ import annotations

import math
import os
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


def stderr_is_a_terminal() -> bool:
    """Is file descriptor 2 a terminal (where Rerun's own log lines appear, mid-line or not)?"""
    try:
        return os.isatty(2)
    except OSError:
        return False


class Console:
    """Where the station's lines go. ``live=None``: rich's live line when ``stream`` is a terminal
    and stderr is not one (``stderr_tty``: None asks file descriptor 2)."""

    def __init__(self, stream: TextIO | None = None, live: bool | None = None, waiting_on: str = "",
                 stderr_tty: bool | None = None):
        self.stream = stream or sys.stdout
        self.waiting_on = waiting_on
        self._live = None
        self._rich = None
        if live is None:
            shared = stderr_is_a_terminal() if stderr_tty is None else stderr_tty
            live = bool(getattr(self.stream, "isatty", lambda: False)()) and not shared
        if live:
            from rich.console import Console as RichConsole
            from rich.live import Live
            from rich.text import Text

            self._rich = RichConsole(file=self.stream, highlight=False)
            self._text = Text
            self._live = Live(Text(""), console=self._rich, auto_refresh=False, transient=True)
            self._live.start()

    @property
    def live(self) -> bool:
        """The status line is rewritten in place at the bottom (rich's Live)."""
        return self._live is not None

    def event(self, line: str) -> None:
        if self._live is not None:
            self._live.console.print(self._text(line))
            self._live.refresh()
        else:
            print(line, file=self.stream, flush=True)

    def status(self, st: Status) -> None:
        line = f"status: {status_line(st, self.waiting_on)}"
        if self._live is not None:
            self._live.update(self._text(line, style="bold"), refresh=True)
        else:
            print(line, file=self.stream, flush=True)

    def close(self) -> None:
        if self._live is not None:
            self._live.stop()
            self._live = None
