"""``--realtime`` on the three real processes (rps-netem, rps-emu, rps-gcs) on 127.0.0.1.

Privileged path (root or CAP_SYS_NICE): the scheduler read back from outside the process
(``os.sched_getscheduler(pid)``) and in its own report is SCHED_FIFO at the asked priority.
Unprivileged path: the same command under ``setpriv`` without CAP_SYS_NICE / CAP_IPC_LOCK (or
as a normal user): one warning line, the process runs and reports SCHED_OTHER. Bounded loops,
no assertion on timing figures (only their shape).
"""

from __future__ import annotations

import json
import os
import selectors
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support.procs import CONFIGS, free_port, start_gcs, stop

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

LATE_KEYS = {"n", "min", "p50", "p99", "p999", "max"}


def _can_rt() -> bool:
    """Whether a child may take SCHED_FIFO (probed, not guessed from the uid)."""
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0


def _unprivileged() -> tuple[str, ...]:
    """A prefix that runs a command without the real-time privileges."""
    if os.geteuid() != 0:
        return ()
    if shutil.which("setpriv") is None:
        pytest.skip("running as root without setpriv: no way to drop CAP_SYS_NICE")
    return ("setpriv", "--inh-caps=-all", "--bounding-set=-sys_nice,-ipc_lock")


def _only_host_warnings(rt: dict) -> bool:
    """No warning but the one about the host's RT throttling being off (a host setting, true of
    some machines: it must then be said, and it is no fault of the process)."""
    rest = [w for w in rt["warnings"] if not w.startswith("RT throttling is off")]
    throttle_said = any(w.startswith("RT throttling is off") for w in rt["warnings"])
    return rest == [] and throttle_said == (not rt["rt_throttle"]["on"])


privileged = pytest.mark.skipif(not _can_rt(), reason="SCHED_FIFO not permitted here (needs root or CAP_SYS_NICE)")


def _netem(prefix: tuple[str, ...], *extra: str) -> subprocess.Popen:
    cmd = [*prefix, sys.executable, "-m", "rps_vehicle_emu.link.cli", "--listen", "udp:127.0.0.1:0",
           "--forward", "udp:127.0.0.1:9", "--stats-interval", "0", "--duration", "3", *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _ready(proc: subprocess.Popen, timeout_s: float = 30.0) -> dict:
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    try:
        assert sel.select(timeout_s), "no ready line in time"
        return json.loads(proc.stdout.readline())
    finally:
        sel.close()


def _finish_netem(proc: subprocess.Popen) -> tuple[dict, str]:
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    return [json.loads(x) for x in out.splitlines() if x.startswith("{")][-1], err


def _emu(tmp_path: Path, prefix: tuple[str, ...], *extra: str) -> tuple[subprocess.Popen, Path]:
    log = tmp_path / "emu.log"
    cmd = [*prefix, sys.executable, "-m", "rps_vehicle_emu.emu.cli", "--json", "--config", str(CONFIGS / "emu.toml"),
           "--gcs", f"udpout:127.0.0.1:{free_port()}", "--duration", "3", "--set", "stats.interval_s=0", *extra]
    return subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT), log


def _emu_lines(proc: subprocess.Popen, log: Path) -> tuple[list[dict], str]:
    try:
        assert proc.wait(timeout=60) == 0
    finally:
        stop(proc)
    text = log.read_text()
    return [json.loads(x) for x in text.splitlines() if x.startswith("{")], text


def _wait_for(predicate, timeout_s: float = 30.0) -> bool:
    for _ in range(int(timeout_s / 0.05)):
        if predicate():
            return True
        time.sleep(0.05)
    return False


def _gcs(tmp_path: Path, prefix: tuple[str, ...], *extra: str) -> tuple[dict, str]:
    """A station with no vehicle for 3 s: the control loop still ticks and times itself."""
    out = tmp_path / "gcs"
    proc = start_gcs(out, free_port(), 3.0, extra=extra, prefix=prefix)
    try:
        assert proc.wait(timeout=90) == 1  # it ran its 3 s; exit 1 says no vehicle was ever heard
    finally:
        stop(proc)
    return json.loads((out / "summary.json").read_text()), (out / "gcs.out").read_text()


# ---- privileged --------------------------------------------------------------------------------
@privileged
def test_netem_realtime_is_in_effect_read_back_from_outside_and_in_its_stats():
    proc = _netem((), "--realtime", "30")
    _ready(proc)
    seen = os.sched_getscheduler(proc.pid), os.sched_getparam(proc.pid).sched_priority
    stats, err = _finish_netem(proc)
    assert seen == (os.SCHED_FIFO, 30)
    rt = stats["realtime"]
    assert rt["in_effect"] and rt["policy"] == "SCHED_FIFO" and rt["priority"] == 30 and _only_host_warnings(rt)
    assert rt["memory_locked"] and rt["watchdog"] and rt["gc_frozen_objects"] > 0
    assert "real-time mode: SCHED_FIFO 30" in err
    assert [x for x in err.splitlines() if "warning" in x and "RT throttling is off" not in x] == []
    assert set(stats["uplink"]["sched_error_ms"]) == LATE_KEYS


@privileged
def test_netem_without_the_flag_stays_at_normal_priority():
    proc = _netem(())
    _ready(proc)
    seen = os.sched_getscheduler(proc.pid)
    stats, err = _finish_netem(proc)
    assert seen == os.SCHED_OTHER
    assert stats["realtime"]["requested"] is None and not stats["realtime"]["in_effect"]
    assert "real-time" not in err


@privileged
def test_emu_realtime_rr_is_in_effect_and_lateness_has_the_shared_shape(tmp_path):
    proc, log = _emu(tmp_path, (), "--realtime", "25", "--realtime-policy", "rr")
    seen = []
    _wait_for(lambda: log.exists() and '"event": "realtime"' in log.read_text())
    try:
        seen.append(os.sched_getscheduler(proc.pid))
    except OSError:  # already gone
        pass
    lines, _ = _emu_lines(proc, log)
    assert seen == [os.SCHED_RR]
    rt_line = next(x for x in lines if x.get("event") == "realtime")
    assert rt_line["policy"] == "SCHED_RR" and rt_line["priority"] == 25
    final = next(x for x in lines if x.get("event") == "exit")
    assert final["realtime"]["in_effect"] and final["realtime"]["watchdog_fired"] == 0
    assert set(final["late_ms"]) == LATE_KEYS and final["late_ms"]["n"] > 0


@privileged
def test_gcs_summary_and_console_say_the_realtime_mode_was_in_effect(tmp_path):
    summary, console = _gcs(tmp_path, (), "--realtime")
    rt = summary["realtime"]
    assert rt["in_effect"] and rt["policy"] == "SCHED_FIFO" and rt["priority"] == 20
    assert rt["requested"] == "SCHED_FIFO 20" and _only_host_warnings(rt)
    assert set(summary["timing"]["tick_late_ms"]) == LATE_KEYS and summary["timing"]["tick_late_ms"]["n"] > 0
    assert "real-time mode: SCHED_FIFO 20" in console
    assert any("real-time mode: SCHED_FIFO 20" in e["text"] for e in summary["events"])


@privileged
def test_the_watchdog_demotes_a_runaway_realtime_loop():
    """A loop that never blocks passes RLIMIT_RTTIME's soft limit: SIGXCPU puts the process
    back at SCHED_OTHER (here with a 50 ms limit; the spin is bounded at 2 s)."""
    code = (
        "import json, os, time\n"
        "from rps_gcs.realtime import RealtimeRequest, enter_realtime\n"
        "m = enter_realtime(RealtimeRequest(priority=1, watchdog_soft_s=0.05), print)\n"
        "t = time.monotonic()\n"
        "while m.watchdog_fired == 0 and time.monotonic() - t < 2.0:\n"
        "    pass\n"
        "print(json.dumps(m.as_dict()))\n"
    )
    d, err = _run_snippet(code)
    assert d["watchdog_fired"] == 1 and d["policy"] == "SCHED_OTHER"
    assert "real-time watchdog" in err


def _run_snippet(code: str) -> tuple[dict, str]:
    """Run ``code`` in a child Python; the JSON of its last stdout line, and its stderr."""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.splitlines()[-1]), p.stderr


# ---- unprivileged ------------------------------------------------------------------------------
def _one_warning(text: str) -> str:
    lines = [x for x in text.splitlines() if "warning: --realtime:" in x]
    assert len(lines) == 1, text
    assert "not permitted" in lines[0] and "running at normal priority" in lines[0]
    return lines[0]


def test_netem_without_the_privilege_warns_once_and_relays(tmp_path):
    proc = _netem(_unprivileged(), "--realtime")
    _ready(proc)
    seen = os.sched_getscheduler(proc.pid)
    stats, err = _finish_netem(proc)
    assert seen == os.SCHED_OTHER
    assert _one_warning(err).startswith("rps-netem: warning")
    assert stats["realtime"]["requested"] == "SCHED_FIFO 20" and not stats["realtime"]["in_effect"]


def test_emu_without_the_privilege_warns_once_and_flies(tmp_path):
    proc, log = _emu(tmp_path, _unprivileged(), "--realtime")
    lines, text = _emu_lines(proc, log)
    assert _one_warning(text).startswith("rps-emu: warning")
    final = next(x for x in lines if x.get("event") == "exit")
    assert final["ticks"] > 0 and not final["realtime"]["in_effect"] and final["realtime"]["policy"] == "SCHED_OTHER"


def test_gcs_without_the_privilege_warns_once_and_runs(tmp_path):
    summary, console = _gcs(tmp_path, _unprivileged(), "--realtime", "15")
    assert _one_warning(console).startswith("rps-gcs: warning")
    rt = summary["realtime"]
    assert rt["requested"] == "SCHED_FIFO 15" and not rt["in_effect"] and rt["policy"] == "SCHED_OTHER"
    assert summary["timing"]["tick_late_ms"]["n"] > 0
    assert "real-time mode: off (SCHED_OTHER; asked for SCHED_FIFO 15)" in console


def test_a_priority_out_of_range_is_a_usage_error():
    p = subprocess.run([sys.executable, "-m", "rps_vehicle_emu.link.cli", "--listen", "udp:127.0.0.1:0",
                        "--forward", "udp:127.0.0.1:9", "--realtime", "100"], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2 and "priority must lie in [1, 99]" in p.stderr


@privileged
def test_a_busy_loop_that_returns_to_the_event_loop_is_not_demoted():
    """The same 50 ms watchdog around an asyncio loop on the real-time processes' selector that
    is busy 1.5 s but returns to the loop every millisecond (a flood, ticks already due): it
    keeps its real-time priority; what the watchdog is for is code that never returns."""
    code = (
        "import asyncio, json, time\n"
        "from rps_gcs.realtime import BlockingSelector, RealtimeRequest, enter_realtime\n"
        "m = enter_realtime(RealtimeRequest(priority=1, watchdog_soft_s=0.05), print)\n"
        "sel = BlockingSelector(block_every_s=0.01)\n"
        "loop = asyncio.SelectorEventLoop(sel)\n"
        "t_end = time.monotonic() + 1.5\n"
        "def busy():\n"
        "    t = time.monotonic()\n"
        "    while time.monotonic() - t < 0.001:\n"
        "        pass\n"
        "    loop.call_soon(busy) if time.monotonic() < t_end and m.watchdog_fired == 0 else loop.stop()\n"
        "loop.call_soon(busy)\n"
        "loop.run_forever()\n"
        "print(json.dumps({**m.as_dict(), 'forced_blocks': sel.forced_blocks}))\n"
    )
    d, err = _run_snippet(code)
    assert d["watchdog_fired"] == 0 and d["policy"] == "SCHED_FIFO", (d, err)
    assert d["forced_blocks"] > 0
