"""What the command lines check before a run starts, so that a fault is one line naming the
option and exit 2 rather than a traceback later (the rerun viewer, its ports, --duration)."""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import sys
import tempfile
from pathlib import Path

# what rps-gcs and rps-sim write into --out; none may be a symlink (issue 28)
OUTPUT_FILES = ("gcs.tlog", "run.rrd", "summary.json", "summary.json.tmp", "metrics.json")


def positive_seconds(value: float | None, option: str = "--duration") -> float | None:
    """``value`` when None or > 0; ValueError naming ``option`` otherwise (0 or -3 used to be taken)."""
    if value is not None and not value > 0:
        raise ValueError(f"{option} {value:g}: must be > 0 seconds")
    return value


def bounded_int(lo: int, hi: int | None = None):
    """An argparse type: an integer in [lo, hi] (hi None: >= lo), told against the option, so
    ``--web-port 0`` is not reported against the config key it stands for."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected an integer") from None
        if value < lo or (hi is not None and value > hi):
            bound = f"lie in [{lo}, {hi}]" if hi is not None else f"be >= {lo}"
            raise argparse.ArgumentTypeError(f"{text}: must {bound}")
        return value
    return parse


tcp_port = bounded_int(1, 65535)  # rerun's 0 (a random port) would leave the station no URL to print
seed = bounded_int(0)  # numpy's SeedSequence takes no negative seed
sysid = bounded_int(1, 255)  # a MAVLink system id


def rerun_executable() -> str | None:
    """The ``rerun`` command: on PATH, or beside this Python (a venv that is not activated)."""
    beside = Path(sys.executable).parent / "rerun"
    return shutil.which("rerun") or (str(beside) if beside.exists() else None)


def _port_taken(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server will: TIME_WAIT is not "in use"
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return True
    return False


def check_viewer(viewer: str, web_port: int, grpc_port: int) -> None:
    """A live viewer can start: the rerun binary is found (put on PATH for the SDK's spawn when it
    sits beside this Python) and, for ``web``, its two ports are free; ValueError says why not
    (a second ``--viewer web`` station used to stream into the first one's viewer)."""
    if viewer == "none":
        return
    exe = rerun_executable()
    if exe is None:
        raise ValueError(f"--viewer {viewer}: no rerun viewer found (pip install rerun-sdk, or --viewer none)")
    bindir = str(Path(exe).parent)
    if bindir not in os.environ.get("PATH", "").split(os.pathsep):
        os.environ["PATH"] = bindir + os.pathsep + os.environ.get("PATH", "")
    if viewer == "web":  # spawn: a native viewer already on grpc_port is reused, as rerun intends
        _check_web_ports(web_port, grpc_port)


def _check_web_ports(web_port: int, grpc_port: int) -> None:
    """Both ports of ``rerun --serve-web`` free and distinct; else one ValueError naming both
    ports, which of them is taken, and a pair free now (two failures to learn both, issue 31)."""
    needs = (f"the web viewer needs two free ports, gRPC {grpc_port} (--grpc-port, display.grpc_port) and "
             f"web {web_port} (--web-port, display.web_port)")
    if web_port == grpc_port:
        raise ValueError(f"--viewer web: {needs}: they are the same port; give them two different ones")
    taken = {port: _port_taken(port) for port in (grpc_port, web_port)}
    if not any(taken.values()):
        return
    said = ", ".join(f"{port} {'in use' if busy else 'free'}" for port, busy in taken.items())
    free_grpc = _free_port_from(grpc_port, avoid={web_port}) if taken[grpc_port] else grpc_port
    free_web = _free_port_from(web_port, avoid={free_grpc}) if taken[web_port] else web_port
    fix = (f"free now: --grpc-port {free_grpc} --web-port {free_web}" if free_grpc and free_web else
           "no free port found near them; choose two with --grpc-port and --web-port")
    raise ValueError(f"--viewer web: {needs}; {said} (another station's viewer?); {fix}")


def _free_port_from(port: int, avoid: set[int | None], tries: int = 50) -> int | None:
    """The first free port after ``port`` in steps of 2 (9876 -> 9878: a second viewer's pair
    stays apart from the first's), not in ``avoid``; None after ``tries``."""
    for candidate in range(port + 2, min(port + 2 * tries, 65535) + 1, 2):
        if candidate not in avoid and not _port_taken(candidate):
            return candidate
    return None


def check_out_dir(text: str) -> Path:
    """The --out directory, created if missing and proven writable; ValueError says why not
    (an empty --out used to write into the cwd; an unwritable one ended in a traceback)."""
    if not text.strip():
        raise ValueError("--out: empty; give the directory for run.rrd, gcs.tlog and summary.json")
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {text}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):  # root passes access() checks; a real write does not lie
            pass
    except OSError as exc:
        raise ValueError(f"--out {text}: not writable: {exc.strerror or exc}") from None
    for name in OUTPUT_FILES:  # rerun's FileSink opens run.rrd through a planted link; refuse first
        if (out / name).is_symlink():
            raise ValueError(f"--out {text}: {out / name}: is a symbolic link; refusing to write through it "
                             f"(remove the link or choose another --out)")
    return out
