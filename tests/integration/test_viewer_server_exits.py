"""The web viewer's server (``rerun --serve-web``, a child of rps-gcs) goes with the station on
every way out: Ctrl-C, SIGTERM, SIGKILL, an error at start-up, an exception out of the process,
and after a live stream that stopped draining (the flush timeout): its ports are free for the
next ``rps-gcs --viewer web``. The real rps-gcs on 127.0.0.1 (free ports); every wait bounded."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from tests.support.procs import free_port

pytestmark = pytest.mark.slow
BIN = Path(sys.executable).parent


def port_free(port: int) -> bool:
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


def wait_until(cond, timeout_s: float, step_s: float = 0.1) -> bool:
    deadline = time.monotonic() + timeout_s
    for _ in range(int(timeout_s / step_s) + 1):
        if cond():
            return True
        if time.monotonic() > deadline:
            break
        time.sleep(step_s)
    return cond()


def server_of(pid: int) -> psutil.Process | None:
    """The station's rerun child, once it has started (bounded by the caller's wait)."""
    try:
        for c in psutil.Process(pid).children(recursive=True):
            if "--serve-web" in c.cmdline():
                return c
    except psutil.Error:
        pass
    return None


def start_station(tmp_path: Path, web: int, grpc: int, connect: str | None = None) -> tuple[subprocess.Popen,
                                                                                            psutil.Process]:
    log = tmp_path / "gcs.log"
    gcs = subprocess.Popen([str(BIN / "rps-gcs"), "--connect", connect or f"udpin:127.0.0.1:{free_port()}",
                            "--out", str(tmp_path / "out"), "--viewer", "web", "--set", f"display.web_port={web}",
                            "--set", f"display.grpc_port={grpc}", "--duration", "120"],
                           stdout=log.open("w"), stderr=subprocess.STDOUT, start_new_session=True)
    box: list = []
    assert wait_until(lambda: box.append(server_of(gcs.pid)) or box[-1] is not None, 60.0), log.read_text()
    return gcs, box[-1]


def assert_server_gone(server: psutil.Process, web: int, grpc: int) -> None:
    assert wait_until(lambda: not server.is_running() or server.status() == psutil.STATUS_ZOMBIE, 30.0), \
        f"rerun --serve-web (pid {server.pid}) outlived the station"
    assert wait_until(lambda: port_free(web) and port_free(grpc), 15.0), "the viewer's ports are still held"


@pytest.fixture
def ports():
    return free_port("tcp"), free_port("tcp")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=["ctrl-c", "sigterm", "sigkill"])
def test_the_server_goes_with_the_station(tmp_path, ports, sig):
    web, grpc = ports
    gcs, server = start_station(tmp_path, web, grpc)
    try:
        assert wait_until(lambda: "web viewer:" in (tmp_path / "gcs.log").read_text(), 60.0)
        os.kill(gcs.pid, sig)  # the station alone: not its group
        gcs.wait(timeout=60)
        assert_server_gone(server, web, grpc)
    finally:
        for p in (gcs,):
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)


def test_the_server_goes_when_the_live_stream_stops_draining(tmp_path, ports):
    """The server frozen (SIGSTOP): the live stream's flush times out, the station goes on (the
    file is whole, no ERROR for it) and still ends the frozen server on Ctrl-C."""
    web, grpc = ports
    gcs, server = start_station(tmp_path, web, grpc)
    try:
        assert wait_until(lambda: "web viewer:" in (tmp_path / "gcs.log").read_text(), 60.0)
        server.suspend()
        time.sleep(4.0)  # several once-a-second flushes against a server that takes nothing
        os.kill(gcs.pid, signal.SIGINT)
        gcs.wait(timeout=60)
        assert_server_gone(server, web, grpc)
        assert "run.rrd: write failed" not in (tmp_path / "gcs.log").read_text()
    finally:
        if gcs.poll() is None:
            gcs.kill()
            gcs.wait(timeout=10)
        if server.is_running():
            server.kill()


def servers_on(web: int) -> list[psutil.Process]:
    """Every ``rerun --serve-web`` on this machine that serves the given web port."""
    found = []
    for p in psutil.process_iter(["cmdline"]):
        cmd = p.info["cmdline"] or []
        if "--serve-web" in cmd and str(web) in cmd:
            found.append(p)
    return found


def test_the_server_goes_when_the_station_cannot_start(tmp_path, ports):
    """--connect names a port another socket holds: rps-gcs exits 2 after the display started.
    The station may start and end its server between two looks, so the proof is the log line
    of the started viewer, then no server left on its port and both ports free."""
    web, grpc = ports
    log = tmp_path / "gcs.log"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as held:
        held.bind(("127.0.0.1", 0))
        gcs = subprocess.Popen([str(BIN / "rps-gcs"), "--connect", f"udpin:127.0.0.1:{held.getsockname()[1]}",
                                "--out", str(tmp_path / "out"), "--viewer", "web", "--set",
                                f"display.web_port={web}", "--set", f"display.grpc_port={grpc}",
                                "--duration", "120"], stdout=log.open("w"), stderr=subprocess.STDOUT,
                               start_new_session=True)
        seen: list[psutil.Process] = []
        wait_until(lambda: gcs.poll() is not None or bool(seen.append(server_of(gcs.pid)) or seen[-1]), 60.0)
        assert gcs.wait(timeout=60) == 2, log.read_text()
    assert "web viewer:" in log.read_text(), "the display never started: nothing to prove"
    for server in [s for s in seen if s is not None][-1:] + servers_on(web):
        assert_server_gone(server, web, grpc)
    assert wait_until(lambda: port_free(web) and port_free(grpc), 15.0), "the viewer's ports are still held"


def test_the_server_goes_when_an_exception_leaves_the_process(tmp_path, ports):
    """A Display never closed: the exception unwinds the interpreter, atexit stops the server."""
    web, grpc = ports
    code = ("import sys, time; from rps_gcs.display.rerun_display import Display\n"
            f"d = Display({str(tmp_path / 'x.rrd')!r}, viewer='web', web_port={web}, grpc_port={grpc})\n"
            "print(d._server.pid, flush=True); time.sleep(1.0); raise RuntimeError('a bug')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 1 and "RuntimeError: a bug" in p.stderr
    server = psutil.Process(int(p.stdout.split()[0])) if psutil.pid_exists(int(p.stdout.split()[0])) else None
    if server is not None:
        assert_server_gone(server, web, grpc)
    assert wait_until(lambda: port_free(web) and port_free(grpc), 15.0)
