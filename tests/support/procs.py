"""The one launcher of our processes (rps-gcs, rps-emu, rps-netem) on 127.0.0.1, for the tests and
for bench/'s measurements.

Each process is started from this interpreter (``python -m``), with its output kept in a log
file (the station's in OUT/gcs.out, beside its summary.json); the returned Popen carries
``name`` and ``log``. A connection given as an int is a 127.0.0.1 UDP port (the station listens
on it, the emulator sends to it); a str is a connection string as the tools take it. Every wait
is bounded in time and polls; ``stop`` ends processes as a user's Ctrl-C does (SIGINT: a clean
exit writes the summary and the final stats) and kills what hangs.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.support import CONFIGS
from tests.support.busy_host import can_realtime, realtime  # re-exported (__all__): the flag launches pass
from tests.support.ports import HOST, free_port

__all__ = ["CONFIGS", "HOST", "can_realtime", "emu_ready_port", "emu_stats", "finish", "fly", "free_port",
           "realtime", "start_emu", "start_gcs", "start_netem", "stop", "summary", "udp_port_of", "wait_bound",
           "wait_exit", "wait_for_line"]


def _connection(conn: int | str, mode: str) -> str:
    return f"{mode}:{HOST}:{conn}" if isinstance(conn, int) else conn


def _sets(sets: tuple[str, ...]) -> list[str]:
    return [arg for s in sets for arg in ("--set", s)]


def start(name: str, args: list[str], log: Path, prefix: tuple[str, ...] = (),
          cwd: Path | None = None) -> subprocess.Popen:
    """``python -m ARGS`` (under ``prefix``, e.g. setpriv ...), its output in ``log``."""
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("w") as out:
        p = subprocess.Popen([*prefix, sys.executable, "-m", *args], stdout=out, stderr=subprocess.STDOUT, cwd=cwd)
    p.name, p.log = name, log
    return p


def start_gcs(out: Path, connect: int | str, duration_s: float, *sets: str, extra: tuple[str, ...] = (),
              prefix: tuple[str, ...] = (), config: str = "gcs.toml", cwd: Path | None = None) -> subprocess.Popen:
    """rps-gcs writing into ``out``; ``extra``: more of its arguments (``realtime()``: the
    real-time mode where permitted); ``sets``: ``--set`` overrides."""
    args = ["rps_gcs.cli", "--config", str(CONFIGS / config), "--connect", _connection(connect, "udpin"),
            "--out", str(out), "--duration", str(duration_s), *extra, *_sets(sets)]
    out.mkdir(parents=True, exist_ok=True)
    return start("rps-gcs", args, out / "gcs.out", prefix, cwd)


def start_emu(log: Path, gcs: int | str, duration_s: float, uplink: str = "delay 250ms",
              downlink: str = "delay 250ms", seed: int | None = 1, *sets: str, extra: tuple[str, ...] = (),
              prefix: tuple[str, ...] = (), config: str = "emu.toml", cwd: Path | None = None) -> subprocess.Popen:
    """rps-emu (JSON stats lines) talking to the station at ``gcs``; ``seed`` None: the config's."""
    args = ["rps_vehicle_emu.emu.cli", "--json", "--config", str(CONFIGS / config), "--gcs", _connection(gcs, "udpout"),
            "--duration", str(duration_s), "--uplink", uplink, "--downlink", downlink,
            *(() if seed is None else ("--seed", str(seed))), *extra, *_sets(sets)]
    return start("rps-emu", args, log, prefix, cwd)


def start_netem(log: Path, listen: str, forward: str, uplink: str, downlink: str, *extra: str,
                cwd: Path | None = None) -> subprocess.Popen:
    """rps-netem between ``listen`` (facing the station) and ``forward`` (the vehicle)."""
    args = ["rps_vehicle_emu.link.cli", "--listen", listen, "--forward", forward, "--uplink", uplink,
            "--downlink", downlink, *extra]
    return start("rps-netem", args, log, cwd=cwd)


def _log_tail(p: subprocess.Popen) -> str:
    log = getattr(p, "log", None)
    return f": {log.read_text(errors='replace')[-2000:]}" if log is not None and log.exists() else ""


def wait_bound(p: subprocess.Popen, port: int, kind: str = "udp", timeout_s: float = 30.0) -> None:
    """Until ``p`` has bound ``port`` (UDP, or a listening TCP socket): a loaded machine can take
    seconds to start a process, and a fixed sleep lost the first datagrams."""
    import psutil

    deadline = time.monotonic() + timeout_s
    for _ in range(int(timeout_s / 0.05) + 1):
        if p.poll() is not None:
            raise RuntimeError(f"{getattr(p, 'name', p.args[:3])} exited with {p.returncode} before binding "
                               f"port {port}{_log_tail(p)}")
        try:
            if any(c.laddr and c.laddr.port == port and (kind == "udp" or c.status == psutil.CONN_LISTEN)
                   for c in psutil.Process(p.pid).net_connections(kind=kind)):
                return
        except psutil.Error:
            pass
        if time.monotonic() > deadline:
            break
        time.sleep(0.05)
    raise TimeoutError(f"{getattr(p, 'name', p.args[:3])}: port {port} not bound within {timeout_s} s")


def udp_port_of(p: subprocess.Popen, timeout_s: float = 10.0) -> int:
    """The 127.0.0.1 UDP port a child bound (the emulator's udpout socket is ephemeral)."""
    import psutil

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for c in psutil.Process(p.pid).net_connections(kind="udp"):
            if c.laddr and c.laddr.ip == HOST:
                return c.laddr.port
        time.sleep(0.05)
    raise TimeoutError(f"pid {p.pid} bound no UDP socket in {timeout_s} s")


def emu_ready_port(p: subprocess.Popen, timeout_s: float = 30.0) -> int:
    """The emulator's bound port, from its JSON 'ready' line."""
    deadline = time.monotonic() + timeout_s
    for _ in range(int(timeout_s / 0.05) + 1):
        for line in p.log.read_text().splitlines():
            if line.startswith("{") and '"ready"' in line:
                return json.loads(line)["bound_port"]
        if p.poll() is not None or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    raise TimeoutError(f"{p.name}: no ready line")


def wait_for_line(path: Path, text: str, timeout_s: float = 20.0) -> bool:
    """Until the log at ``path`` holds ``text``; False on timeout."""
    deadline = time.monotonic() + timeout_s
    for _ in range(int(timeout_s / 0.1) + 1):
        if path.exists() and text in path.read_text(errors="replace"):
            return True
        if time.monotonic() > deadline:
            break
        time.sleep(0.1)
    return False


def stop(*procs: subprocess.Popen | None, timeout_s: float = 10.0) -> dict[str, float | None]:
    """SIGINT each (a clean exit writes the summary / final stats), then wait for each in turn up
    to ``timeout_s`` and kill what hangs. Returns each one's seconds from SIGINT to its exit, by
    name: 0.0 when it had exited already, None when it was killed."""
    procs = tuple(p for p in procs if p is not None)
    signalled = {}
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            signalled[p] = time.monotonic()
    answered: dict[str, float | None] = {}
    for p in procs:
        name = getattr(p, "name", str(p.pid))
        try:
            p.wait(timeout=timeout_s)
            answered[name] = round(time.monotonic() - signalled[p], 2) if p in signalled else 0.0
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)
            answered[name] = None
    return answered


def wait_exit(p: subprocess.Popen, timeout_s: float) -> None:
    """Until ``p`` exits on its own (its --duration), else ``stop`` it."""
    try:
        p.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        stop(p)


def emu_stats(log: Path, event: str = "exit") -> dict | None:
    """The emulator's last JSON stats line of kind ``event`` (it prints one at exit)."""
    last = None
    for line in log.read_text().splitlines():
        if line.startswith("{"):
            try:
                d = json.loads(line)
            except json.JSONDecodeError:
                continue
            if d.get("event") == event:
                last = d
    return last


def summary(out: Path) -> dict:
    """The station's summary.json in ``out``."""
    return json.loads((out / "summary.json").read_text())


def fly(out: Path, duration_s: float, uplink: str = "delay 250ms", downlink: str = "delay 250ms",
        sets: tuple[str, ...] = (), emu_config: str = "emu.toml", gcs_config: str = "gcs.toml") -> subprocess.Popen:
    """Start a station and an emulator; returns the station process (the emulator is its ``emu``
    attribute; ``finish`` stops both). Both in the real-time mode where permitted: the callers
    check settling, measured delays and sample counts (busy_host.realtime)."""
    port = free_port()
    gcs = start_gcs(out, port, duration_s, *sets, config=gcs_config, extra=realtime())
    time.sleep(0.3)
    # the vehicle's duration is an upper bound (finish() stops it after the station): counted from
    # its own start, it ran out first where the station's start-up took seconds longer (a loaded
    # run's clean Case II flight ended in a station failsafe, the HUD banner said FAILSAFE)
    gcs.emu = start_emu(out / "emu.log", port, duration_s + 60, uplink, downlink, config=emu_config,
                        extra=realtime())
    return gcs


def finish(gcs: subprocess.Popen, timeout_s: float) -> dict:
    """Wait for ``fly``'s station (bounded), stop both, return the station's summary."""
    try:
        gcs.wait(timeout=timeout_s)
    finally:
        stop(gcs, gcs.emu)
    return summary(Path(gcs.args[gcs.args.index("--out") + 1]))
