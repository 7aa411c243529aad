"""What the command lines check before a run starts, so that a fault is one line naming the
option and exit 2 rather than a traceback later (the rerun viewer, its ports, --duration)."""

from __future__ import annotations

import os
import shutil
import socket
import sys
import tempfile
from pathlib import Path

# what rps-gcs and rps-sim write into --out; none may be a symlink (issue 28)
OUTPUT_FILES = ("gcs.tlog", "run.rrd", "run.backup.rrd", "summary.json", "summary.json.tmp", "metrics.json")


def positive_seconds(value: float | None, option: str = "--duration") -> float | None:
    """``value`` when None or > 0; ValueError naming ``option`` otherwise (0 or -3 used to be taken)."""
    if value is not None and not value > 0:
        raise ValueError(f"{option} {value:g}: must be > 0 seconds")
    return value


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
    if viewer != "web":  # spawn: a native viewer already on grpc_port is reused, as rerun intends
        return
    ports = ((grpc_port, "--grpc-port", "display.grpc_port"), (web_port, "--web-port", "display.web_port"))
    taken = [p for p in ports if _port_taken(p[0])]
    if taken:  # both named at once: a user learns every port to move in one try, not two
        named = " and ".join(f"{port} ({flag}, {key})" for port, flag, key in taken)
        fix = " ".join(f"{flag} {port + 2}" for port, flag, _ in taken)
        raise ValueError(f"--viewer {viewer}: port{'s' if len(taken) > 1 else ''} {named} in use (another "
                         f"station's viewer?); a second station: {fix}")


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
