"""The campaign's progress line: rich's bar with the ETA on a terminal, plain lines otherwise
(one at most every ``every_s`` seconds, and the last), so a log file stays readable."""

from __future__ import annotations

import sys
import time
from typing import TextIO


def eta_text(elapsed_s: float, ran: int, remaining: int) -> str:
    if remaining == 0:
        return "0 s"
    if ran == 0:
        return "?"
    return f"{elapsed_s / ran * remaining:.0f} s"


class CampaignProgress:
    """``advance(n)`` as chunks finish; a context manager (the bar closes on exit)."""

    def __init__(self, total: int, done: int, stream: TextIO | None = None, tty: bool | None = None,
                 every_s: float = 5.0, label: str = "campaign"):
        self.total, self.done, self.ran = total, done, 0
        self.stream = stream or sys.stdout
        self.tty = self.stream.isatty() if tty is None else tty
        self.every_s, self.label = every_s, label
        self.t0 = self.last = time.monotonic()
        self._bar = self._task = None

    def __enter__(self) -> "CampaignProgress":
        if self.tty:
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                                       TimeRemainingColumn)

            self._bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                                 console=Console(file=self.stream))
            self._bar.start()
            self._task = self._bar.add_task(f"{self.label}: scenarios", total=self.total, completed=self.done)
        else:
            self._line(force=True)
        return self

    def advance(self, n: int) -> None:
        self.done += n
        self.ran += n
        if self._bar is not None:
            self._bar.update(self._task, advance=n)
        else:
            self._line(force=self.done >= self.total)

    def _line(self, force: bool) -> None:
        now = time.monotonic()
        if not force and now - self.last < self.every_s:
            return
        self.last = now
        pct = 100.0 * self.done / self.total if self.total else 100.0
        print(f"{self.label}: {self.done}/{self.total} scenarios ({pct:.0f} %), {now - self.t0:.0f} s, "
              f"ETA {eta_text(now - self.t0, self.ran, self.total - self.done)}", file=self.stream, flush=True)

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.stop()
