"""Benchmark rps-netem's scheduling accuracy and throughput on 127.0.0.1.

    .venv/bin/python bench/link_scheduling.py [--duration 10] [--no-doc]

1. Scheduling error (time just before the relay's sendto minus the model's deliver_at),
   p50/p99/max per direction, with both directions carrying 200 packets/s through
   "delay 300ms 50ms" at once, for each event-loop selector (SelectSelector, asyncio default).
2. The highest packet rate each direction sustains with no loss it was not told to make:
   the rate steps up until received < sent (spec "delay 300ms 50ms limit 1000000").

Writes JSON to stdout and rewrites docs/link-performance.md (unless --no-doc).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import selectors
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
STAMP = struct.Struct("!Id")
SPEC = "delay 300ms 50ms"


def _udp() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for opt in (socket.SO_RCVBUF, socket.SO_SNDBUF):
        s.setsockopt(socket.SOL_SOCKET, opt, 8 << 20)
    s.bind(("127.0.0.1", 0))
    return s


def _addr(text: str) -> tuple[str, int]:
    host, port = text.removeprefix("udp:").rsplit(":", 1)
    return host, int(port)


class RelayProc:
    def __init__(self, uplink: str, downlink: str, selector: str, rt: bool = False):
        self.client, self.sink = _udp(), _udp()
        cmd = [sys.executable, "-m", "rps_vehicle_emu.link.cli", "--listen", "udp:127.0.0.1:0",
               "--forward", f"udp:127.0.0.1:{self.sink.getsockname()[1]}", "--uplink", uplink,
               "--downlink", downlink, "--seed", "1", "--stats-interval", "0", "--selector", selector,
               *(["--realtime", "20"] if rt else [])]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        if not sel.select(15):
            raise RuntimeError("rps-netem did not start")
        ready = json.loads(self.proc.stdout.readline())
        self.listen, self.forward_local = _addr(ready["listen"]), _addr(ready["forward_local"])
        # register the client and learn nothing else: the sink replies to forward_local
        self.client.sendto(b"hi", self.listen)
        self.sink.settimeout(5)
        self.sink.recv(100)

    def stop(self) -> dict:
        self.proc.send_signal(signal.SIGTERM)
        out, _ = self.proc.communicate(timeout=20)
        self.client.close()
        self.sink.close()
        return [json.loads(line) for line in out.splitlines() if line.startswith("{")][-1]


class Receiver(threading.Thread):
    def __init__(self, sock: socket.socket):
        super().__init__(daemon=True)
        self.sock = sock
        self.sock.settimeout(0.2)
        self.count = 0
        self.delays: list[float] = []
        self.stop_flag = False

    def run(self) -> None:
        while not self.stop_flag:
            try:
                data = self.sock.recv(65535)
            except socket.timeout:
                continue
            except OSError:
                return
            t = time.monotonic()
            if len(data) >= STAMP.size:
                self.count += 1
                self.delays.append(t - STAMP.unpack_from(data)[1])


def pace(jobs: list[tuple[socket.socket, tuple[str, int]]], rate_hz: float, duration_s: float, size: int = 64) -> int:
    """Send rate_hz datagrams/s on each (socket, dest) for duration_s; returns count per job."""
    n = int(rate_hz * duration_s)
    pad = b"\x00" * max(0, size - STAMP.size)
    t0 = time.monotonic()
    for i in range(n):
        due = t0 + i / rate_hz
        delay = due - time.monotonic()
        if delay > 0.0005:
            time.sleep(delay - 0.0003)
        for sock, dest in jobs:
            sock.sendto(STAMP.pack(i, time.monotonic()) + pad, dest)
    return n


def scheduling_run(selector: str, duration_s: float, rt: bool = False) -> dict:
    load = os.getloadavg()[0]
    r = RelayProc(SPEC, SPEC, selector, rt)
    up_rx, down_rx = Receiver(r.sink), Receiver(r.client)
    up_rx.start()
    down_rx.start()
    n = pace([(r.client, r.listen), (r.sink, r.forward_local)], 200.0, duration_s)
    time.sleep(0.5)
    up_rx.stop_flag = down_rx.stop_flag = True
    stats = r.stop()
    out = {"selector": selector, "priority": "SCHED_FIFO 20" if rt else "normal", "loadavg_1min": round(load, 2),
           "rate_hz": 200, "duration_s": duration_s, "spec": SPEC}
    for name, rx in (("uplink", up_rx), ("downlink", down_rx)):
        out[name] = {"sent": n, "received": rx.count, "sched_error_ms": stats[name]["sched_error_ms"]}
    return out


def max_rate(direction: str, rates: list[int], step_s: float) -> dict:
    spec = SPEC + " limit 1000000"
    steps = []
    best = None
    for rate in rates:
        r = RelayProc(spec if direction == "uplink" else "", spec if direction == "downlink" else "", "select")
        tx, dest, rx_sock = ((r.client, r.listen, r.sink) if direction == "uplink"
                             else (r.sink, r.forward_local, r.client))
        rx = Receiver(rx_sock)
        rx.start()
        t0 = time.monotonic()
        n = pace([(tx, dest)], rate, step_s)
        achieved = n / (time.monotonic() - t0)
        time.sleep(0.6)
        rx.stop_flag = True
        stats = r.stop()
        s = stats[direction]
        step = {"rate_hz": rate, "offered_hz": round(achieved), "sent": n, "received": rx.count,
                "relay_received": s["received"], "model_lost": s.get("lost", 0),
                "sched_error_ms": s["sched_error_ms"]}
        steps.append(step)
        ok = rx.count == n and achieved >= 0.95 * rate
        if not ok:
            break
        best = rate
    return {"direction": direction, "max_lossless_rate_hz": best, "steps": steps}


def write_doc(result: dict, command: str) -> None:
    lines = [
        "# rps-netem performance",
        "",
        "Measured by `bench/link_scheduling.py` on this host; rerun it to refresh this file.",
        "",
        f"Command: `{command}`",
        "",
        f"Host: {result['host']}",
        "",
        "## Scheduling error at 200 packets/s, both directions at once, `" + SPEC + "`",
        "",
        "Error = time just before the relay's `sendto` minus the model's intended send time.",
        "Goal (docs/netem.md): never early, p50 <= 0.5 ms, p99 <= 2 ms, max <= 20 ms.",
        "The host has 2 vCPUs shared with other work (see loadavg); tails above a few ms come from the",
        "relay process not being scheduled, which `SCHED_FIFO` removes.",
        "",
        "| selector | relay priority | loadavg | direction | packets | received "
        "| min ms | p50 ms | p99 ms | p99.9 ms | max ms |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for run in result["scheduling"]:
        for d in ("uplink", "downlink"):
            e = run[d]["sched_error_ms"]
            lines.append(f"| {run['selector']} | {run['priority']} | {run['loadavg_1min']} | {d} | "
                         f"{run[d]['sent']} | {run[d]['received']} | {e['min']} | "
                         f"{e['p50']} | {e['p99']} | {e['p999']} | {e['max']} |")
    lines += [
        "",
        "## Highest lossless packet rate per direction (`" + SPEC + " limit 1000000`, 64-byte datagrams)",
        "",
        "The rate steps up until a datagram the model did not drop fails to arrive (or the sender",
        "cannot keep up). The sender and the receiver are one Python process, so on a 2-vCPU host",
        "they compete with the relay for CPU; the numbers are a lower bound for the relay alone.",
        "",
        "| direction | max lossless rate (packets/s) | step: rate, received/sent, sched p99/max ms |",
        "|---|---|---|",
    ]
    for mr in result["max_rate"]:
        steps = "; ".join(f"{s['rate_hz']}/s: {s['received']}/{s['sent']}, "
                          f"{s['sched_error_ms']['p99']}/{s['sched_error_ms']['max']}" for s in mr["steps"])
        lines.append(f"| {mr['direction']} | {mr['max_lossless_rate_hz']} | {steps} |")
    lines.append("")
    (ROOT / "docs").mkdir(exist_ok=True)
    (ROOT / "docs" / "link-performance.md").write_text("\n".join(lines))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=10.0, help="seconds per scheduling run")
    ap.add_argument("--step", type=float, default=2.0, help="seconds per rate step")
    ap.add_argument("--rates", default="1000,4000,8000,16000,24000,32000,48000,64000")
    ap.add_argument("--repeat", type=int, default=2, help="scheduling runs per selector (host load varies)")
    ap.add_argument("--rt", action="store_true",
                    help="also run the relay with --realtime 20 (SCHED_FIFO needs privileges)")
    ap.add_argument("--no-doc", action="store_true")
    args = ap.parse_args()
    runs = [("select", False), ("default", False)] * args.repeat
    if args.rt:
        runs += [("select", True), ("default", True)]
    result = {
        "host": f"{platform.platform()}, Python {platform.python_version()}, {os.cpu_count()} CPUs, "
                f"loadavg {', '.join(f'{x:.2f}' for x in os.getloadavg())}",
        "scheduling": [scheduling_run(sel, args.duration, rt) for sel, rt in runs],
        "max_rate": [max_rate(d, [int(x) for x in args.rates.split(",")], args.step) for d in ("uplink", "downlink")],
    }
    print(json.dumps(result, indent=2))
    if not args.no_doc:
        write_doc(result, "cd /work/main && .venv/bin/python bench/link_scheduling.py " + " ".join(sys.argv[1:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
