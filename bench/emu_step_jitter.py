"""Step-time jitter of rps-emu at its real-time plant rate.

Runs the real process (``python -m rps_vehicle_emu.emu.cli``) for ``--duration`` seconds
sending to a local sink socket (which drains and counts ATTITUDE), then reads the process's
own exit stats (JSON on stderr): lateness of each plant tick behind its absolute deadline
(p50/p99/max), catch-up steps (overruns) and the process's CPU share.

    .venv/bin/python bench/emu_step_jitter.py --duration 10 [--attitude-hz 100] [--config configs/emu_jsbsim.toml]
        [-- extra rps-emu args]
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--attitude-hz", type=float, default=50.0)
    ap.add_argument("--config", default=str(ROOT / "configs" / "emu.toml"), help="the emulator's config file")
    ap.add_argument("extra", nargs="*", help="extra rps-emu arguments (after --)")
    args = ap.parse_args(argv)
    from pymavlink.dialects.v20 import common as mv

    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.settimeout(0.05)
    cmd = [sys.executable, "-m", "rps_vehicle_emu.emu.cli", "--json", "--config", args.config,
           "--gcs", f"udpout:127.0.0.1:{sink.getsockname()[1]}", "--duration", str(args.duration),
           "--set", f"rates.attitude_hz={args.attitude_hz}", *args.extra]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    rx = mv.MAVLink(None, 0, 0)
    rx.robust_parsing = True
    n_att, t_end = 0, time.monotonic() + args.duration + 30
    while proc.poll() is None and time.monotonic() < t_end:
        try:
            data = sink.recv(65536)
        except socket.timeout:
            continue
        n_att += sum(1 for m in rx.parse_buffer(data) or [] if m.get_type() == "ATTITUDE")
    if proc.poll() is None:
        proc.kill()
    err = proc.communicate(timeout=10)[1]
    stats = [json.loads(line) for line in err.splitlines() if line.startswith("{")]
    final = next(s for s in reversed(stats) if s.get("event") == "exit")
    print("command:", " ".join(cmd))
    print("| duration | plant ticks | overrun steps | late p50 | late p99 | late max | CPU | ATTITUDE rx |")
    late = final["late_ms"]
    print(f"| {final['t_s']:.1f} s | {final['ticks']} | {final['overruns']} | {late['p50']:.3f} ms "
          f"| {late['p99']:.3f} ms | {late['max']:.3f} ms | {final['cpu_pct']:.1f} % "
          f"| {n_att} ({n_att / max(final['t_s'], 1e-9):.1f} Hz) |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
