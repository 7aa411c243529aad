"""make demo: the emulator and the ground station on loopback, the paper's Case II link.

Starts ``rps-emu`` (0.25 s uplink, 0.25 s downlink, the paper's uncertainties) and ``rps-gcs``
flying the prefiltered 0.35 rad step for about 30 s, prints the station's summary and how to
open the recording, and stops both processes.
"""

from __future__ import annotations

import argparse
import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from rps_gcs.config.packaged import STATION_PACKAGE, VEHICLE_PACKAGE, packaged_config
from rps_gcs.preflight import rerun_executable


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="rps-demo")
    ap.add_argument("--out", default="out/demo")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--configs", default=None, help="a folder with gcs.toml and emu.toml (default: the packaged ones)")
    ap.add_argument("--emu-config", default="emu.toml",
                    help="the emulator's file (emu_jsbsim.toml: JSBSim's F-16, docs/jsbsim.md)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    port = free_udp_port()
    if a.configs:
        gcs_toml, emu_toml = Path(a.configs) / "gcs.toml", Path(a.configs) / a.emu_config
    else:
        gcs_toml = packaged_config(STATION_PACKAGE, "gcs.toml")
        emu_toml = packaged_config(VEHICLE_PACKAGE, a.emu_config)
    gcs = subprocess.Popen([sys.executable, "-m", "rps_gcs.cli", "--config", str(gcs_toml),
                            "--connect", f"udpin:127.0.0.1:{port}", "--out", str(out),
                            "--duration", str(a.duration)])
    time.sleep(0.5)
    with (out / "emu.log").open("w") as emu_log:
        emu = subprocess.Popen([sys.executable, "-m", "rps_vehicle_emu.emu.cli", "--config", str(emu_toml),
                                "--gcs", f"udpout:127.0.0.1:{port}", "--duration", str(a.duration + 5)],
                               stdout=emu_log, stderr=subprocess.STDOUT)
        try:
            rc = gcs.wait(timeout=a.duration + 30)
        finally:
            for p in (gcs, emu):
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
                    try:
                        p.wait(timeout=5)
                    except subprocess.TimeoutExpired:
                        p.kill()
    summary_path = out / "summary.json"
    if rc != 0 or not summary_path.exists():
        print(f"rps-demo: the ground station failed (exit {rc}); see {out}", file=sys.stderr)
        return 1
    s = json.loads(summary_path.read_text())
    print_summary(s, out, plant_of(emu_toml))
    return 0 if s.get("status") else 1


def plant_of(emu_toml: Path) -> str:
    """What the emulator flies, in words: the paper's model of vehicle.toml or a JSBSim aircraft."""
    from rps_vehicle_emu.emu.config import load_emu_config

    v = load_emu_config(emu_toml).file.vehicle
    return v.describe() if v.model == "jsbsim" else "the paper's model, Case II"


def print_summary(s: dict, out: Path, plant: str) -> None:
    """What the demo flight did, from its summary.json; ``plant``: what the emulator flew."""
    summary_path = out / "summary.json"
    print(f"\n=== rps demo: {plant}, over MAVLink/UDP on 127.0.0.1 ===")
    print(f"controller {s['controller']} / predictor {s['predictor']} ({s['predictor_horizon_mode']} horizon), "
          f"{s['control_rate_hz']:g} Hz")
    rtt = s.get("measured_rtt_s")
    print(f"link: configured up {s['uplink_delay_s']} s / down {s['downlink_delay_s']} s; measured "
          + (f"RTT {rtt:.3f} s, up {s['measured_uplink_s']:.3f} s, down {s['measured_downlink_s']:.3f} s"
             if rtt else "nothing (no TIMESYNC reply)"))
    sp = s.get("spread")
    if sp:
        print("link over the flight (p5-p95): " + ", ".join(
            f"{k[:-2]} {sp[k]['p5']:.3f}-{sp[k]['p95']:.3f} s" for k in ("rtt_s", "uplink_s", "downlink_s")))
    times = s["health"]["time_in_status_s"]
    print("station: " + ", ".join(f"{k} {v:.1f} s" for k, v in times.items() if v >= 0.05)
          + f"; samples not flown: {s['samples_over_age']} over the {s['sample_age_bound_s']:.2f} s age bound, "
          f"{s['backlog_dropped']} read as a backlog")
    if s.get("status"):
        print(f"status {s['status']}: IAE {s['iae_theta_rad_s']:.3f} rad·s, final |γ_ref − γ| "
              f"{s['final_abs_error_rad']:.4f} rad, n_yc p-p over the last 5 s {s['n_yc_peak_to_peak_last_5s_g']:.3f} g"
              + ("" if s["lambda_hat_final"] is None else f", λ̂ {s['lambda_hat_final']:.3f} s"))
    print(f"files: {summary_path}, {out / 'gcs.tlog'}, {out / 'run.rrd'}, {out / 'emu.log'}")
    print(f"open the quickened display: {rerun_executable() or 'rerun'} {out / 'run.rrd'}")


if __name__ == "__main__":
    sys.exit(main())
