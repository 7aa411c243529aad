"""The newcomer's bad-input walk (issue 12): every runtime fault of the real command lines is one
line naming the thing (address, path, device, option) and exit 2, never a traceback. Run from
another directory, on 127.0.0.1 only, each bounded."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.ports import free_port

BIN = Path(sys.executable).parent


def _run(tool: str, *args: str, cwd: Path, timeout: float = 60.0, env: dict | None = None):
    r = subprocess.run([str(BIN / tool), *args], cwd=cwd, capture_output=True, text=True, timeout=timeout,
                       stdin=subprocess.DEVNULL, env=env)
    assert "Traceback" not in r.stdout + r.stderr, r.stdout + r.stderr
    return r


def _error_line(r) -> str:
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith(("rps-gcs:", "rps-emu:", "rps-sim:", "rps-netem:"))]
    assert len(lines) == 1, r.stderr
    return lines[0]


@pytest.fixture
def taken_udp():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    yield s.getsockname()[1]
    s.close()


@pytest.fixture
def taken_tcp():
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.bind(("127.0.0.1", 0))
    s.listen()
    yield s.getsockname()[1]
    s.close()


def test_gcs_port_in_use_names_the_address(tmp_path, taken_udp):
    r = _run("rps-gcs", "--connect", f"udpin:127.0.0.1:{taken_udp}", "--out", "o", "--duration", "1", cwd=tmp_path)
    assert r.returncode == 2
    assert f"--connect udpin:127.0.0.1:{taken_udp}: address already in use" in _error_line(r)


def test_gcs_missing_serial_device_names_it(tmp_path):
    if Path("/dev/ttyUSB9").exists():
        pytest.skip("this machine has a /dev/ttyUSB9")
    r = _run("rps-gcs", "--connect", "/dev/ttyUSB9:57600", "--out", "o", "--duration", "1", cwd=tmp_path)
    assert r.returncode == 2 and "--connect /dev/ttyUSB9:57600: no such device" in _error_line(r)


@pytest.mark.parametrize("tool, args", [("rps-gcs", ["--duration", "1"]), ("rps-sim", ["configs/case2.toml"])])
def test_unwritable_out_names_the_path(tmp_path, tool, args):
    r = _run(tool, *args, "--out", "/proc/nope", cwd=tmp_path)
    assert r.returncode == 2 and "--out /proc/nope: not writable" in _error_line(r)


def _suggested(line: str) -> tuple[int, int]:
    m = re.search(r"free now: --grpc-port (\d+) --web-port (\d+)$", line)
    assert m, line
    return int(m[1]), int(m[2])


def test_a_second_web_viewer_is_refused_naming_both_ports(tmp_path, taken_tcp):
    """One port taken: the line still names both (what the viewer needs), says which is taken,
    and gives a pair to use that keeps the free one."""
    web = free_port("tcp")
    r = _run("rps-gcs", "--viewer", "web", "--set", f"display.grpc_port={taken_tcp}", "--web-port", str(web),
             "--out", "o", "--duration", "1", cwd=tmp_path)
    line = _error_line(r)
    assert r.returncode == 2
    assert (f"needs two free ports, gRPC {taken_tcp} (--grpc-port, display.grpc_port) and web {web} "
            f"(--web-port, display.web_port); {taken_tcp} in use, {web} free") in line
    grpc_fix, web_fix = _suggested(line)
    assert grpc_fix not in (taken_tcp, web) and web_fix == web


def test_both_taken_viewer_ports_are_named_in_one_error(tmp_path):
    """Issue 31, item 3: the error named one port at a time (two failures to learn both); the
    ports are options, as rerun's own CLI has them (--web-viewer-port is rerun's name)."""
    socks = [socket.socket(socket.AF_INET, socket.SOCK_STREAM) for _ in range(2)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
            s.listen()
        grpc, web = (s.getsockname()[1] for s in socks)
        r = _run("rps-gcs", "--viewer", "web", "--grpc-port", str(grpc), "--web-viewer-port", str(web), "--out", "o",
                 "--duration", "1", cwd=tmp_path)
    finally:
        for s in socks:
            s.close()
    line = _error_line(r)
    assert r.returncode == 2
    assert (f"gRPC {grpc} (--grpc-port, display.grpc_port) and web {web} (--web-port, display.web_port); "
            f"{grpc} in use, {web} in use") in line
    grpc_fix, web_fix = _suggested(line)
    assert len({grpc, web, grpc_fix, web_fix}) == 4


def test_one_port_for_both_viewer_ports_is_refused(tmp_path):
    port = str(free_port("tcp"))
    r = _run("rps-gcs", "--viewer", "web", "--grpc-port", port, "--web-port", port, "--out", "o",
             "--duration", "1", cwd=tmp_path)
    assert r.returncode == 2 and "they are the same port" in _error_line(r)


@pytest.mark.parametrize("flag", ["--web-port", "--web-viewer-port", "--grpc-port"])
def test_a_port_out_of_range_is_told_against_the_option(tmp_path, flag):
    r = _run("rps-gcs", "--viewer", "web", flag, "0", "--out", "o", "--duration", "1", cwd=tmp_path)
    assert r.returncode == 2
    named = "--grpc-port" if "grpc" in flag else "--web-port/--web-viewer-port"
    assert r.stderr.splitlines()[-1] == f"rps-gcs: error: argument {named}: 0: must lie in [1, 65535]"


def test_spawn_finds_the_viewer_beside_python_without_an_activated_venv(tmp_path, monkeypatch):
    from rps_gcs.preflight import check_viewer

    if not (BIN / "rerun").exists():
        pytest.skip("no rerun beside this Python")
    monkeypatch.setenv("PATH", "/usr/bin:/bin")
    check_viewer("spawn", 9090, 9876)
    assert os.environ["PATH"].split(os.pathsep)[0] == str(BIN)


@pytest.mark.parametrize("tool, args, named", [
    ("rps-gcs", ["--out", "o", "--duration", "-3"], "--duration -3: must be > 0"),
    ("rps-emu", ["--duration", "0"], "--duration 0: must be > 0"),
    ("rps-sim", ["margin", "configs/case2.toml", "--max-delay", "-1"], "--max-delay -1: must be > 0"),
    ("rps-sim", ["margin", "configs/case2.toml", "--step", "0"], "--step 0: must be > 0"),
    ("rps-gcs", ["--out", "o", "--pilot", "udpout:127.0.0.1:14600"], "--pilot 'udpout:127.0.0.1:14600': udpout is not"),
    ("rps-emu", ["--gcs", "tcp:127.0.0.1:5760"], "--gcs 'tcp:127.0.0.1:5760': tcp is not taken here"),
    ("rps-netem", ["--listen", "udpout:127.0.0.1:0", "--forward", "udp:127.0.0.1:9"], "--listen 'udpout:127.0.0.1:0'"),
    ("rps-netem", ["--listen", "udp:no.such.host.invalid:0", "--forward", "udp:127.0.0.1:9", "--duration", "1"],
     "udp:no.such.host.invalid:0: host 'no.such.host.invalid'"),
])
def test_bad_values_are_one_line_naming_the_option(tmp_path, tool, args, named):
    r = _run(tool, *args, cwd=tmp_path)
    assert r.returncode == 2 and named in _error_line(r)


def test_netem_port_in_use_names_the_address(tmp_path, taken_udp):
    r = _run("rps-netem", "--listen", f"udp:127.0.0.1:{taken_udp}", "--forward", "udp:127.0.0.1:9",
             "--duration", "1", cwd=tmp_path)
    assert r.returncode == 2 and f"udp:127.0.0.1:{taken_udp}: cannot bind: Address already in use" in _error_line(r)


def test_emu_port_in_use_names_the_option(tmp_path, taken_udp):
    r = _run("rps-emu", "--gcs", f"udpin:127.0.0.1:{taken_udp}", "--duration", "1", cwd=tmp_path)
    assert r.returncode == 2 and f"--gcs udpin:127.0.0.1:{taken_udp}: Address already in use" in _error_line(r)


def test_the_udp_forms_are_taken_by_every_tool(tmp_path):
    """udp: (the option's direction), udpin: for what binds, udpout: for what sends."""
    assert _run("rps-netem", "--listen", "udpin:127.0.0.1:0", "--forward", "udpout:127.0.0.1:9",
                "--duration", "0.5", cwd=tmp_path).returncode == 0
    assert _run("rps-emu", "--gcs", "udp:127.0.0.1:9", "--gcs", "udpout:127.0.0.1:9", "--duration", "0.5",
                cwd=tmp_path).returncode == 0
    r = _run("rps-gcs", "--connect", "udp:127.0.0.1:0", "--out", "o", "--duration", "1", cwd=tmp_path)
    assert r.returncode == 1 and "no vehicle was ever heard" in r.stderr  # heard nothing: exit 1, said
