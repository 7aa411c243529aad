"""How busy the host was while a live test ran: added to the report of a failing one.

A live test (it starts rps-gcs / rps-emu / rps-netem, or flies a closed loop in real time)
that fails on a loaded machine looks like a bug: "never engaged", too few ticks, a late
downlink. Its failure report gets a "busy host" section, so a reader can tell the two apart:

- the host: /proc/loadavg at the failure, the share of the test's wall time in which some
  task waited for a CPU (/proc/pressure/cpu "some", where the kernel has PSI), and how late a
  10 ms sleep woke during the test (a background thread in each pytest process samples it all
  the time; a quiet 2-core host wakes it well under 1 ms late, p99);
- the processes' own view: the tick lateness each rps-gcs (summary.json, timing.tick_late_ms)
  and rps-emu (its last JSON stats line, late_ms and overruns) wrote during the test file.

``host_delay`` (a fixture) hands a test the same sampler, for tests that bound a figure by
what the host allowed during their flight instead of by an idle machine's number.
"""

from __future__ import annotations

import json
import os
import socket
import struct
import subprocess
import sys
import threading
import time
from collections import deque
from functools import cache
from pathlib import Path

import pytest

SLEEP_S = 0.010
LIVE_DIRS = ("tests/integration/", "tests/reliability/", "tests/newcomer/", "tests/sitl/")
# a 10 ms sleep's wake-up lateness (p99) above which the report calls the host busy: an idle
# 2-core host measured 0.1-0.3 ms, beside stress-ng --cpu 2 it measured tens of ms
BUSY_P99_MS = 5.0
BUSY_PSI_SHARE = 0.25  # of the test's wall time with some task waiting for a CPU
MAX_FILES = 12  # process reports listed at most (a file can fly dozens of processes)


@cache
def can_realtime() -> bool:
    """Whether a child may take SCHED_FIFO here (probed once, not guessed from the uid)."""
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0


def realtime() -> tuple[str, ...]:
    """``--realtime`` where it takes effect, else nothing: for the live flights whose checks
    depend on timing (engaging in time, tick and telemetry counts, measured delays). In the
    real-time mode (SCHED_FIFO 20 after start-up, src/rps_gcs/realtime.py) rps-gcs, rps-emu and
    rps-netem take the CPU from a busy host's normal-priority tasks when a tick is due, as a
    deployment that must hold its timing on a shared host runs them (docs/performance.md: p99
    lateness 0.1-1 ms beside two CPU hogs, against 8-115 ms at normal priority); on an idle host
    it changes none of what is checked. Without the privilege (no root or CAP_SYS_NICE) the
    flights run at normal priority, as before."""
    return ("--realtime",) if can_realtime() else ()


SO_TIMESTAMPNS = 35  # Linux (asm-generic/socket.h); Python's socket module does not name it


def stamp_arrivals(sock: socket.socket) -> None:
    """Ask the kernel to stamp each datagram's arrival on ``sock`` (Linux; elsewhere nothing)."""
    if sys.platform == "linux":
        sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)


def arrival_s(ancillary) -> float:
    """When a datagram read with ``recvmsg(n, 64)`` reached the socket (monotonic s), from the
    kernel's stamp, not when this process read it: a test that times a process's replies is at
    normal priority, and on a busy host it wakes tens of ms late (that is not the process's
    delay). Without a stamp (not Linux, or not asked for), the read time."""
    now_mono, now_real = time.monotonic(), time.time()
    for level, kind, payload in ancillary:
        if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(payload) >= 16:
            sec, ns = struct.unpack("qq", payload[:16])
            return now_mono - (now_real - (sec + ns * 1e-9))
    return now_mono


class HostDelaySampler(threading.Thread):
    """Sleeps 10 ms again and again and records how late each wake-up was, with its time.
    The recording is bounded (about 30 min at 100 wake-ups a second). The thread needs the
    GIL to wake, so a test holding it in pure Python adds to the figure (at most the 5 ms
    switch interval a wake-up); the processes under test are other processes and do not."""

    def __init__(self, maxlen: int = 180_000):
        super().__init__(name="busy-host-sampler", daemon=True)
        self.samples: deque[tuple[float, float]] = deque(maxlen=maxlen)
        self._halt = threading.Event()

    def run(self) -> None:
        while not self._halt.is_set():
            t0 = time.monotonic()
            time.sleep(SLEEP_S)
            t1 = time.monotonic()
            self.samples.append((t1, t1 - t0 - SLEEP_S))

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=1.0)

    def late_ms(self, t0: float, t1: float | None = None) -> dict:
        """The wake-up lateness between monotonic times t0 and t1 (now): n, p50, p99, max in ms,
        and the share of wake-ups more than 5 ms late."""
        t1 = time.monotonic() if t1 is None else t1
        late = sorted(d for t, d in list(self.samples) if t0 <= t <= t1)
        if not late:
            return {"n": 0, "p50": None, "p99": None, "max": None, "over_5ms": None}
        q = lambda p: round(1e3 * late[min(len(late) - 1, int(p * len(late)))], 2)  # noqa: E731
        return {"n": len(late), "p50": q(0.5), "p99": q(0.99), "max": round(1e3 * late[-1], 2),
                "over_5ms": round(sum(d > 0.005 for d in late) / len(late), 3)}


def psi_cpu_some_us() -> int | None:
    """/proc/pressure/cpu "some" total (µs some task waited for a CPU), None without PSI."""
    try:
        for line in Path("/proc/pressure/cpu").read_text().splitlines():
            if line.startswith("some"):
                return int(dict(kv.split("=") for kv in line.split()[1:])["total"])
    except (OSError, KeyError, ValueError):
        pass
    return None


def loadavg() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def _is_live(item: pytest.Item) -> bool:
    path = item.nodeid.split("::")[0]
    return item.get_closest_marker("slow") is not None or path.startswith(LIVE_DIRS)


def _fmt(late: dict | None) -> str:
    if not late or late.get("p50") is None:
        return "no samples"
    return f"p50 {late['p50']} ms, p99 {late['p99']} ms, max {late['max']} ms (n {late['n']})"


def process_figures(base: Path, since_wall: float) -> list[str]:
    """The tick lateness every rps-gcs and rps-emu wrote under ``base`` since ``since_wall``
    (epoch s): the station's summary.json, the emulator's last JSON line with late_ms."""
    lines: list[str] = []
    try:
        paths = [p for p in base.rglob("*") if p.is_file() and p.stat().st_mtime >= since_wall
                 and (p.name == "summary.json" or p.suffix in (".log", ".out", ".jsonl"))]
    except OSError:
        return lines
    for p in sorted(paths, key=lambda p: p.stat().st_mtime):
        rel = p.relative_to(base)
        try:
            if p.name == "summary.json":
                s = json.loads(p.read_text())
                t = (s.get("timing") or {}).get("tick_late_ms")
                if t:
                    rt = (s.get("realtime") or {}).get("policy", "?")
                    lines.append(f"rps-gcs {rel}: ticks late {_fmt(t)}; status {s.get('status')}, scheduler {rt}")
                continue
            last = None
            for text in p.read_text(errors="replace").splitlines():
                if text.startswith("{") and '"late_ms"' in text:
                    last = text
            if last is not None:
                d = json.loads(last)
                lines.append(f"rps-emu {rel}: ticks late {_fmt(d.get('late_ms'))}, {d.get('overruns')} overruns "
                             f"in {d.get('ticks')} ticks, cpu {d.get('cpu_pct')} % ({d.get('event')} line)")
        except (OSError, ValueError, AttributeError, TypeError):
            continue
    if len(lines) > MAX_FILES:
        lines = lines[:MAX_FILES] + [f"... and {len(lines) - MAX_FILES} more under {base}"]
    return lines


class BusyHost:
    """The plugin: starts the sampler in the process that runs tests, notes when each test file
    and each test began, and writes the section into a failing live test's report."""

    def __init__(self, config: pytest.Config):
        self.config = config
        self.sampler: HostDelaySampler | None = None
        self.file: str | None = None
        self.file_wall = time.time()
        self.test_t0 = time.monotonic()
        self.test_psi0: int | None = None
        self.file_t0 = time.monotonic()

    def _ensure_sampler(self) -> HostDelaySampler:
        if self.sampler is None:
            self.sampler = HostDelaySampler()
            self.sampler.start()
        return self.sampler

    @pytest.hookimpl(tryfirst=True)
    def pytest_runtest_setup(self, item: pytest.Item) -> None:
        self._ensure_sampler()
        path = item.nodeid.split("::")[0]
        if path != self.file:  # module fixtures fly in the first test's setup: count from there
            self.file, self.file_wall, self.file_t0 = path, time.time() - 1.0, time.monotonic()
        self.test_t0, self.test_psi0 = time.monotonic(), psi_cpu_some_us()

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_makereport(self, item: pytest.Item, call: pytest.CallInfo):
        report = yield
        if report.failed and _is_live(item):
            try:
                report.sections.append(("busy host", self.describe(item)))
            except Exception as exc:  # the report of the failure itself must never be lost
                report.sections.append(("busy host", f"could not describe the host: {exc!r}"))
        return report

    def describe(self, item: pytest.Item) -> str:
        now = time.monotonic()
        wall = max(now - self.test_t0, 1e-6)
        late = self._ensure_sampler().late_ms(self.test_t0, now)
        psi1 = psi_cpu_some_us()
        share = None if psi1 is None or self.test_psi0 is None else (psi1 - self.test_psi0) / 1e6 / wall
        busy = (late["p99"] or 0) > BUSY_P99_MS or (share or 0) > BUSY_PSI_SHARE
        verdict = ("BUSY: timing failures here may be the load, not the code" if busy
                   else "quiet: a timing failure here is likely a real one")
        out = [f"verdict: the host was {verdict}"
               f" (busy: a 10 ms sleep woke p99 > {BUSY_P99_MS} ms late, or CPU pressure > {BUSY_PSI_SHARE:.0%})",
               f"load average (1, 5, 15 min) {loadavg()} on {os.cpu_count()} CPUs",
               f"a 10 ms sleep in this pytest process over the test's {wall:.1f} s woke late: {_fmt(late)}"
               + (f", {late['over_5ms']:.1%} of wake-ups > 5 ms late" if late["n"] else ""),
               # a module fixture's flights ran in the file's first setup, before this test began
               f"... and since this test file began ({now - self.file_t0:.1f} s ago): "
               f"{_fmt(self._ensure_sampler().late_ms(self.file_t0, now))}",
               "CPU pressure (/proc/pressure/cpu some): "
               + ("not available" if share is None
                  else f"some task waited for a CPU {min(share, 1.0):.0%} of the test's time")]
        tmp = getattr(self.config, "_tmp_path_factory", None)
        if tmp is not None:
            try:
                figures = process_figures(tmp.getbasetemp(), self.file_wall)
            except OSError:
                figures = []
            out += ["the processes' ticks during this test file:", *(f"  {x}" for x in figures)] if figures else \
                ["no rps-gcs summary.json or rps-emu stats line written under the test's temporary directories"]
        return "\n".join(out)


def register(config: pytest.Config) -> None:
    if hasattr(config, "workerinput") or not config.pluginmanager.hasplugin("xdist") or \
            not getattr(config.option, "numprocesses", None):
        config.pluginmanager.register(BusyHost(config), "busy_host")  # the processes that run tests


@pytest.fixture(scope="session")
def host_delay(request) -> HostDelaySampler:
    """The sampler of this pytest process (started if it was not)."""
    plugin = request.config.pluginmanager.get_plugin("busy_host")
    if plugin is None:
        plugin = BusyHost(request.config)
        request.config.pluginmanager.register(plugin, "busy_host")
    return plugin._ensure_sampler()
