import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import pytest

from tests.support.busy_host import host_delay, register as register_busy_host  # noqa: F401  (host_delay: a fixture)

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
FAST = ROOT / "src" / "rps_sim" / "fast"

os.environ.setdefault("RERUN", "on")

# The order files are handed out in: make test's first part gives whole files to two workers
# (--dist loadfile --no-loadscope-reorder) in collection order, so a long file started last ends
# the run late. Files are sorted by their selected tests' measured seconds, longest first (the
# real-time flights), then by their number of selected tests (xdist's own default). The seconds
# are tests/durations.json: each make test records what every test took (RPS_TEST_DURATIONS)
# and `make test-durations` turns the last run's records into that table (tools/test_durations.py).
DURATIONS = ROOT / "tests" / "durations.json"
SECONDS: Counter[str] = Counter()  # this session's, by node id (pytest_runtest_logreport)

WARM_DONE_ENV, WARM_PID_ENV = "RPS_TEST_NUMBA_WARM_DONE", "RPS_TEST_NUMBA_WARM_PID"
WARM_WAIT_S = 600.0  # then a test compiles what it needs itself, as without the warm-up
# The kernels take ~2.5 min of CPU to compile (docs/performance.md), ~7 min beside two CPU hogs:
# a test that waited for the warm-up and then compiled anyway (two compiles at once) outran the
# 300 s timeout. So the files whose first test may wait for the warm-up (WARM_FILES) have the
# wait added to their timeout, and the wait lasts while the warm-up is alive, up to WARM_WAIT_S.
WARM_FILES = ("tests/sim/", "tests/newcomer/test_doc_commands.py")


def pytest_configure(config):
    # a failing live test's report says how busy the host was (tests/support/busy_host.py)
    register_busy_host(config)
    config._rps_t0 = time.monotonic()


def pytest_runtest_logreport(report):
    """Each test's seconds (setup, call and teardown: a module fixture's in its first test), for
    RPS_TEST_DURATIONS; the controller sees every worker's reports."""
    SECONDS[report.nodeid] += report.duration


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """make test runs pytest twice and says both parts' counts on its last line: each run
    writes its own (pytest's summary words, e.g. "843 passed, 2 failed, 3 skipped in 512.3s")
    to the file RPS_TEST_COUNTS names, and what each test took to the file RPS_TEST_DURATIONS
    names (JSON, node id -> seconds). The controller only (an xdist worker has no summary)."""
    if hasattr(config, "workerinput"):
        return
    if path := os.environ.get("RPS_TEST_DURATIONS"):
        Path(path).write_text(json.dumps({k: round(v, 3) for k, v in sorted(SECONDS.items())}, indent=0) + "\n")
    path = os.environ.get("RPS_TEST_COUNTS")
    if not path:
        return
    parts, _ = terminalreporter.build_summary_stats_line()
    words = ", ".join(text for text, _ in parts if not text.endswith("deselected")) or "no tests ran"
    elapsed = time.monotonic() - config._rps_t0
    Path(path).write_text(f"{words} in {int(elapsed // 60)}:{int(elapsed % 60):02d}\n")


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    """The selected tests (trylast: after -m and -k took theirs), file by file: the files whose
    tests took longest first, then those with the most tests (DURATIONS says why)."""
    seconds = json.loads(DURATIONS.read_text()) if DURATIONS.exists() else {}
    base_s = float(config.getini("timeout") or 0.0)
    for item in items:
        own = item.get_closest_marker("timeout")
        own_s = float(own.args[0]) if own is not None and own.args else base_s
        if item.nodeid.startswith(WARM_FILES) and own_s > 0:
            item.add_marker(pytest.mark.timeout(own_s + WARM_WAIT_S), append=False)
    file_s, per_file = Counter(), Counter()
    for item in items:
        path = item.nodeid.split("::")[0]
        file_s[path] += seconds.get(item.nodeid, 0.0)
        per_file[path] += 1
    items.sort(key=lambda item: (-file_s[path := item.nodeid.split("::")[0]], -per_file[path]))


def _fast_cache_is_warm() -> bool:
    """True when numba's cache holds the kernel of the current sources (the stamp
    is the one rps_sim.fast.jit_cache writes; read without importing the package)."""
    spec = importlib.util.spec_from_file_location("_rps_jit_cache", FAST / "jit_cache.py")
    jit_cache = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(jit_cache)
    return jit_cache.is_warm(FAST / "__pycache__")


def pytest_sessionstart(session):
    """The controller (not an xdist worker) compiles the fast engine's kernels in the background
    while the first files, real-time flights, run (tools/numba_warmup.py says why)."""
    if hasattr(session.config, "workerinput") or WARM_DONE_ENV in os.environ or _fast_cache_is_warm():
        return
    done = Path(tempfile.mkdtemp(prefix="rps-numba-warmup-")) / "done"
    session.config._rps_numba_warmup = subprocess.Popen(
        [sys.executable, "-m", "tools.numba_warmup", str(done)], cwd=ROOT,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.environ[WARM_DONE_ENV], os.environ[WARM_PID_ENV] = str(done), str(session.config._rps_numba_warmup.pid)


def pytest_sessionfinish(session):
    warmup = getattr(session.config, "_rps_numba_warmup", None)
    if warmup is not None and warmup.poll() is None:
        warmup.terminate()
        warmup.wait(timeout=10)
    if warmup is not None:
        shutil.rmtree(Path(os.environ[WARM_DONE_ENV]).parent, ignore_errors=True)


def _alive(pid: int) -> bool:
    """The warm-up still running (a zombie, exited but not yet reaped by the controller, is not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        if Path("/proc/self").exists():
            return False
    try:  # no /proc (macOS)
        os.kill(pid, 0)
    except OSError:
        return False
    return True


@pytest.fixture(scope="session")
def numba_warm() -> None:
    """Waits (bounded) for the background compile of the fast engine, when one was started."""
    done = os.environ.get(WARM_DONE_ENV)
    if not done:
        return
    pid, deadline = int(os.environ[WARM_PID_ENV]), time.monotonic() + WARM_WAIT_S
    while not Path(done).exists() and _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.2)


@pytest.fixture(scope="session")
def configs_dir() -> Path:
    return CONFIGS
