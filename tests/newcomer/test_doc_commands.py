"""Every shell command in README.md and docs/*.md, run as written from another directory with
the venv's tools on PATH (as after ``source .venv/bin/activate``), bounded and on 127.0.0.1.

The commands of one ```sh block run in order in one fresh directory: a server (rps-emu,
rps-netem, a station without --duration, rps-ident fly) is left running while the next starts,
a finite command is waited for; at the end of the block every server still running gets SIGINT,
as a user's Ctrl-C. A command passes when it prints no traceback and exits 0, or exits as the
interrupted server it is (rps-gcs says "no vehicle was ever heard" with exit 1 when its vehicle
was not part of the block). MAVProxy (make install brings it) is a server too, its stdin a pipe
nobody writes to, as a terminal nobody types into (at end of input it quits). Blocks that need
SITL, PX4, mavlink-router or make are skipped (listed below)."""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support.browser import interrupt

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
TOOLS = ("rps-gcs", "rps-emu", "rps-netem", "rps-sim", "rps-ident", "mavproxy.py")
# a block with one of these needs what this machine may lack (SITL, PX4, the clone's Makefile)
NEEDS_MORE = {"make": "runs in the clone (make demo / make test are this suite's own entry points)",
              "arduplane": "ArduPlane SITL", "export": "PX4 SIH paths", "python": "a SITL harness",
              "pytest": "the SITL tests", "PX4_SIMULATOR=sihsim": "PX4 SIH",
              "mavlink-routerd": "mavlink-router (a C++ program built from its own repository)"}
# finite commands that need an input an earlier command of a real flight would have made
NEEDS_INPUT = {("rps-ident", "tlog"): "fits the tlog of a flown excitation (an interrupted fly has none)"}
SERVER_WAIT_S = 6.0  # a server runs this long before the next command of its block starts
FINITE_TIMEOUT_S = 180.0
BLOCK_RUN_S = 12.0  # a block's servers run at least this long in all
# what a block's servers must have printed before the block ends (bounded: at most the extra
# seconds given): the two-terminal flight's station, started last, flies a few seconds after its
# start, later on a loaded machine (a run beside a busy machine was interrupted 1.4 s into its flight)
FLYING = r"status: t +\d+\.\d s \| REMOTE \(flying\) \| RTT 0\.\d\d s"
# (the router block's station flies through MAVProxy: tests/integration/test_router_live.py checks more)
BLOCK_UNTIL = {"README.md#2": ("rps-gcs", FLYING, 30.0), "README.md#4": ("rps-gcs", FLYING, 30.0)}


def sh_blocks(path: Path) -> list[list[str]]:
    """The commands of every ```sh block: continuation lines joined, comments and blanks dropped."""
    blocks, text = [], path.read_text()
    for body in re.findall(r"^```sh\n(.*?)^```", text, flags=re.S | re.M):
        joined = re.sub(r"\\\n\s*", " ", body)
        cmds = []
        for line in joined.splitlines():
            words = shlex.split(line, comments=True)
            if words:
                cmds.append(line.split(" #")[0].strip() if "#" in line else line.strip())
        blocks.append(cmds)
    return blocks


def _words(cmd: str) -> list[str]:
    return shlex.split(cmd, comments=True)


def is_server(cmd: str) -> bool:
    w = _words(cmd)
    if w[0] in ("rps-emu", "rps-netem"):
        return "--duration" not in w
    if w[0] == "mavproxy.py":
        return True
    if w[0] == "rps-gcs":
        return "--duration" not in w and "--print-config" not in w
    return w[:2] == ["rps-ident", "fly"]


def runs_the_engine(cmds: list[str]) -> bool:
    return any(_words(c)[0] == "rps-sim" for c in cmds)


# the blocks that run rps-sim last: by then the fast engine's kernels are compiled (tests/conftest.py)
CASES = sorted(((f"{p.relative_to(ROOT)}#{i}", cmds) for p in DOCS for i, cmds in enumerate(sh_blocks(p))),
               key=lambda case: runs_the_engine(case[1]))


def _skip_reason(cmds: list[str]) -> str | None:
    for c in cmds:
        first = _words(c)[0]
        if first in NEEDS_MORE:
            return NEEDS_MORE[first]
        if first == "source":
            continue
        if first not in TOOLS:
            return f"not an rps command: {first}"
    return None


def _start(cmd: str, cwd: Path, n: int):
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", "PYTHONUNBUFFERED": "1"}
    log = (cwd / f"cmd{n}.log").open("w")
    stdin = subprocess.PIPE if _words(cmd)[0] == "mavproxy.py" else subprocess.DEVNULL
    p = subprocess.Popen(cmd, shell=True, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT,
                         stdin=stdin, start_new_session=True)
    return p, cwd / f"cmd{n}.log"


def _verdict(cmd: str, rc: int, out: str, interrupted: bool) -> str | None:
    """None when the command ran as documented, else why not."""
    if "Traceback" in out:
        return f"traceback:\n{out[-3000:]}"
    if "is in use" in out or "address already in use" in out.lower():
        pytest.skip(f"{cmd}: a port it names is taken on this machine by something else: {out[-300:]}")
    w = _words(cmd)
    if tuple(w[:2]) in NEEDS_INPUT:
        return None if rc in (1, 2) and len(out.strip().splitlines()) == 1 else f"rc {rc}, not one line:\n{out}"
    if rc == 0:
        return None
    if w[0] in ("rps-gcs", "rps-ident") and rc == 1 and ("no vehicle was ever heard" in out or "never engaged" in out):
        return None  # its vehicle is not part of this block: it says so and exits 1
    if interrupted and rc in (-signal.SIGINT, 128 + signal.SIGINT):
        return None
    return f"rc {rc}:\n{out[-3000:]}"


@pytest.mark.slow
@pytest.mark.parametrize("where, cmds", CASES, ids=[c[0] for c in CASES])
def test_doc_commands_run_as_written_from_another_directory(request, tmp_path, where, cmds):
    reason = _skip_reason(cmds)
    if reason:
        pytest.skip(reason)
    if runs_the_engine(cmds):
        request.getfixturevalue("numba_warm")
    started, t0 = [], time.monotonic()
    try:
        for n, cmd in enumerate(c for c in cmds if _words(c)[0] != "source"):
            p, log = _start(cmd, tmp_path, n)
            started.append((cmd, p, log))
            if is_server(cmd):
                time.sleep(SERVER_WAIT_S)
                if _words(cmd)[:2] == ["rps-ident", "fly"]:  # a flight that ends: the next one takes its port
                    interrupt(p)
            else:
                p.wait(timeout=FINITE_TIMEOUT_S)
        if any(is_server(cmd) for cmd, _, _ in started):  # a block of finite commands is done
            time.sleep(max(0.0, BLOCK_RUN_S - (time.monotonic() - t0)))
        if where in BLOCK_UNTIL:
            tool, pattern, extra_s = BLOCK_UNTIL[where]
            log = next(log for cmd, _, log in started if cmd.startswith(tool))
            t_end = time.monotonic() + extra_s
            while time.monotonic() < t_end and not re.search(pattern, log.read_text()):
                time.sleep(0.5)
    finally:
        running = {id(p) for _, p, _ in started if p.poll() is None or p.returncode in (-2, 130)}
        for _, p, _ in started:
            interrupt(p)  # a user's Ctrl-C to the process group, SIGKILL if it hangs
            if p.stdin is not None:
                p.stdin.close()
    failures = [f"{cmd}: {why}" for cmd, p, log in started
                if (why := _verdict(cmd, p.returncode, log.read_text(), id(p) in running))]
    assert not failures, "\n".join(failures)
    if where in BLOCK_UNTIL:  # what the block's servers had to print, they printed
        tool, pattern, _ = BLOCK_UNTIL[where]
        out = next(log.read_text() for cmd, _, log in started if cmd.startswith(tool))
        assert re.search(pattern, out), out[-3000:]
    if where == "README.md#2":  # the two-terminal flight: the live console and the viewer URL
        gcs = next(log.read_text() for cmd, _, log in started if cmd.startswith("rps-gcs"))
        assert "web viewer: http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy" in gcs
        verify = subprocess.run([str(BIN / "rerun"), "rrd", "verify", str(tmp_path / "out/flight/run.rrd")],
                                capture_output=True, text=True, timeout=120)
        assert verify.returncode == 0, verify.stdout + verify.stderr  # the footer, written at the end
        assert "write_footer" not in gcs  # and no warning about it on a normal run
