"""Starting and stopping the real processes (rps-emu, rps-gcs) on 127.0.0.1 for the tests."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from busy_host import can_realtime, realtime  # noqa: F401 - the real-time flag, where it takes effect

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"


class FrameCapture:
    """The file a pymavlink MAVLink object writes to: the bytes of the last frame(s) sent."""

    def __init__(self):
        self.buf = b""

    def write(self, b) -> None:
        self.buf += bytes(b)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_udp_bound(proc: subprocess.Popen, port: int, timeout_s: float = 20.0) -> None:
    """Wait until ``proc`` has bound UDP ``port`` (a loaded machine can take seconds to start
    a process: a fixed sleep lost the first datagrams). Bounded in time and polls."""
    import psutil

    deadline = time.monotonic() + timeout_s
    for _ in range(int(timeout_s / 0.05) + 1):
        if proc.poll() is not None:
            raise RuntimeError(f"{proc.args[:3]} exited with {proc.returncode} before binding port {port}")
        try:
            if any(c.laddr and c.laddr.port == port for c in psutil.Process(proc.pid).net_connections(kind="udp")):
                return
        except psutil.Error:
            pass
        if time.monotonic() > deadline:
            break
        time.sleep(0.05)
    raise TimeoutError(f"port {port} not bound within {timeout_s} s")


def wait_for_line(path: Path, text: str, timeout_s: float = 20.0) -> bool:
    """Wait (polling, bounded in time) until the log at ``path`` holds ``text``; False on timeout."""
    deadline = time.monotonic() + timeout_s
    for _ in range(int(timeout_s / 0.1) + 1):
        if path.exists() and text in path.read_text(errors="replace"):
            return True
        if time.monotonic() > deadline:
            break
        time.sleep(0.1)
    return False


def start_gcs(out: Path, port: int, duration_s: float, *sets: str, extra: tuple[str, ...] = (),
              prefix: tuple[str, ...] = (), config: str = "gcs.toml") -> subprocess.Popen:
    """``extra``: more rps-gcs arguments; ``prefix``: a command it runs under (setpriv ...)."""
    args = [*prefix, sys.executable, "-m", "rps_gcs.cli", "--config", str(CONFIGS / config), "--connect",
            f"udpin:127.0.0.1:{port}", "--out", str(out), "--duration", str(duration_s), *extra]
    for s in sets:
        args += ["--set", s]
    out.mkdir(parents=True, exist_ok=True)
    return subprocess.Popen(args, stdout=(out / "gcs.out").open("w"), stderr=subprocess.STDOUT)


def start_emu(log: Path, port: int, duration_s: float, uplink: str = "delay 250ms",
              downlink: str = "delay 250ms", seed: int = 1, extra: tuple[str, ...] = (),
              prefix: tuple[str, ...] = (), config: str = "emu.toml") -> subprocess.Popen:
    args = [*prefix, sys.executable, "-m", "rps_vehicle_emu.emu.cli", "--json", "--config", str(CONFIGS / config),
            "--gcs", f"udpout:127.0.0.1:{port}", "--duration", str(duration_s), "--uplink", uplink,
            "--downlink", downlink, "--seed", str(seed), *extra]
    return subprocess.Popen(args, stdout=log.open("w"), stderr=subprocess.STDOUT)


def stop(*procs: subprocess.Popen | None, timeout_s: float = 10.0) -> None:
    """SIGINT (a clean exit writes the summary / final stats), then kill what hangs."""
    procs = tuple(p for p in procs if p is not None)
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def fly(out: Path, duration_s: float, uplink: str = "delay 250ms", downlink: str = "delay 250ms",
        sets: tuple[str, ...] = (), emu_config: str = "emu.toml", gcs_config: str = "gcs.toml") -> subprocess.Popen:
    """Start a station and an emulator; returns the station process (the emulator is stopped
    by the caller via the returned object's ``emu`` attribute). Both in the real-time mode where
    permitted: the callers check settling, measured delays and sample counts (busy_host.realtime)."""
    port = free_udp_port()
    gcs = start_gcs(out, port, duration_s, *sets, config=gcs_config, extra=realtime())
    time.sleep(0.3)
    # the vehicle's duration is an upper bound (finish() stops it after the station): counted from
    # its own start, it ran out first where the station's start-up took seconds longer (a loaded
    # run's clean Case II flight ended in a station failsafe, the HUD banner said FAILSAFE)
    gcs.emu = start_emu(out / "emu.log", port, duration_s + 60, uplink, downlink, config=emu_config,
                        extra=realtime())
    return gcs


def finish(gcs: subprocess.Popen, timeout_s: float) -> dict:
    try:
        gcs.wait(timeout=timeout_s)
    finally:
        stop(gcs, gcs.emu)
    return json.loads((Path(gcs.args[gcs.args.index("--out") + 1]) / "summary.json").read_text())


def _case2_flights(tmp_path_factory):
    """Two flights at once (clean Case II link; and 5 % loss + 20 ms jitter both ways)."""
    base = tmp_path_factory.mktemp("flights")
    clean = fly(base / "clean", 24.0)
    lossy = fly(base / "lossy", 24.0, "delay 250ms 20ms loss 5%", "delay 250ms 20ms loss 5%")
    return {"clean": (base / "clean", finish(clean, 60)), "lossy": (base / "lossy", finish(lossy, 60))}
