"""One PX4 SITL (SIH airplane) flight flown by rps-gcs (or rps-ident) through rps-netem,
measured by an independent observer on PX4's own, undelayed API/offboard MAVLink link.

    python tests/sitl/px4_harness.py --scenario step --one-way-ms 250 --out DIR [--config F] [--set K=V ...]

Scenarios: ``step`` (the station flies the profile), ``ident`` (rps-ident flies its excitation in
OFFBOARD and writes a profile). Ports (px4-rc.mavlink, instance 0): the GCS link sends from 18570
to 14550, where rps-netem listens (facing the vehicle) and forwards to the station on 14560; the
observer binds 14540, the API link's remote port (PX4 sends from 14580), with no delay.

The take-off is ../shared/sitl/PX4.md's recipe: SIH_F_T_MAX 6 and the HIL airframe's airspeeds,
MANUAL for ~2 s, then AUTO.TAKEOFF and arm; PX4 hands over to AUTO.LOITER at the take-off
altitude, which is the mode the station must hand back. Shared pieces (the private network
namespace, process start/stop, the reference series and the metrics) come from harness.py,
which this file does not change. Every wait is bounded. Needs PX4_BIN (the px4 binary) and
PX4_ETC (its etc dir). Writes DIR/result.json like harness.py.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

# harness.py beside this file: on sys.path as this script's folder, or as a test file's under pytest
from harness import Observer, flight_metrics, load_rows, run_in_private_netns, start, stop

ROOT = Path(__file__).resolve().parents[2]
VEHICLE_PORT, STATION_PORT, OBSERVER_PORT = 14550, 14560, 14540
MAIN_MANUAL, MAIN_AUTO, MAIN_OFFBOARD = 1, 4, 6
SUB_TAKEOFF, SUB_LOITER = 2, 3
AUTO_LOITER = (MAIN_AUTO << 16) | (SUB_LOITER << 24)
TAKEOFF_ALT_M = 40.0
# ../shared/sitl/PX4.md: the SIH airplane leaves the runway with 6 N, and flies the HIL airframe's speeds
PARAMS = {"SIH_F_T_MAX": 6.0, "FW_AIRSPD_MIN": 7.0, "FW_AIRSPD_TRIM": 10.0, "FW_AIRSPD_MAX": 12.0,
          "MIS_TAKEOFF_ALT": TAKEOFF_ALT_M}
G = 9.80665


def main_mode(custom_mode: int | None) -> int | None:
    return None if custom_mode is None else (custom_mode >> 16) & 0xFF


class Px4Observer(Observer):
    """The ground truth: PX4's API/offboard link (UDP 14540 <- 14580, no delay), read in a thread."""

    def __init__(self, log_path: Path):
        self.params: dict[str, float] = {}
        super().__init__(log_path, f"udpin:127.0.0.1:{OBSERVER_PORT}", heartbeat_before_heard=False)

    def _row(self, now: float, m) -> dict | None:
        kind = m.get_type()
        t = now - self.t0
        if kind == "HEARTBEAT" and m.get_srcSystem() == 1 and m.type != 6:
            self.mode, self.armed = m.custom_mode, bool(m.base_mode & 128)
            return {"t": t, "k": "hb", "mode": m.custom_mode, "armed": self.armed}
        if kind == "LOCAL_POSITION_NED":  # the same row kind as harness.py's GLOBAL_POSITION_INT
            self.alt_m = -m.z
            return {"t": t, "k": "gpi", "tb": m.time_boot_ms * 1e-3, "alt": self.alt_m,
                    "gamma": math.atan2(-m.vz, math.hypot(m.vx, m.vy))}
        if kind == "VFR_HUD":
            self.airspeed = m.airspeed
            return {"t": t, "k": "hud", "V": m.airspeed, "thr": m.throttle}
        if kind == "HIGHRES_IMU":
            return {"t": t, "k": "imu", "tb": m.time_usec * 1e-6, "nz": -m.zacc / G}
        if kind == "ATTITUDE":
            return {"t": t, "k": "att", "tb": m.time_boot_ms * 1e-3, "pitch": m.pitch, "roll": m.roll}
        if kind == "PARAM_VALUE":
            self.params[m.param_id] = m.param_value
            return None
        if kind == "STATUSTEXT":
            self.texts.append((t, m.text))
            return {"t": t, "k": "text", "text": m.text}
        return None

    def set_mode(self, main: int, sub: int = 0) -> None:
        self.command(176, 1, main, sub)  # MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED

    def request_streams(self, rate_hz: float) -> None:
        for msg_id in (32, 74, 105, 30):  # LOCAL_POSITION_NED, VFR_HUD, HIGHRES_IMU, ATTITUDE
            self.command(511, msg_id, 1e6 / rate_hz)

    def set_params(self, values: dict[str, float]) -> None:
        for name, value in values.items():
            if not abs(self.params.get(name, math.nan) - value) <= 1e-4:  # unknown (NaN) too
                self.m.mav.param_set_send(1, 1, name.encode(), value, 9)  # MAV_PARAM_TYPE_REAL32
                self.m.mav.param_request_read_send(1, 1, name.encode(), -1)  # the set's echo does not come here


def take_off(obs: Px4Observer) -> None:
    """PX4.md's recipe: the parameters, MANUAL for ~2 s, AUTO.TAKEOFF + arm, then AUTO.LOITER."""
    obs.wait("first heartbeat", lambda: obs.mode is not None, 30)
    obs.request_streams(50.0)
    obs.wait("parameters set", lambda: all(abs(obs.params.get(k, math.nan) - v) < 1e-4 for k, v in PARAMS.items()),
             20, poll_s=0.5, every=lambda: obs.set_params(PARAMS))
    last = [0.0]

    def arm_attempt():
        if time.monotonic() - last[0] > 3.0:  # arming is refused for ~10 s after boot (heading reference)
            last[0] = time.monotonic()
            obs.set_mode(MAIN_MANUAL)  # TECS forgets its boot altitude reference (PX4 issue #27344)
            time.sleep(2.0)
            obs.set_mode(MAIN_AUTO, SUB_TAKEOFF)
            time.sleep(0.3)
            obs.command(400, 1)  # MAV_CMD_COMPONENT_ARM_DISARM
    obs.wait("armed", lambda: obs.armed, 90, every=arm_attempt)
    obs.wait("AUTO.LOITER after the take-off", lambda: obs.mode == AUTO_LOITER and obs.alt_m > TAKEOFF_ALT_M - 10,
             150)
    obs.wait("a level loiter", lambda: _level_for(obs, 3.0), 60)


def _level_for(obs: Px4Observer, span_s: float) -> bool:
    now = obs.now()
    rows = [r for r in obs.rows[-600:] if r["k"] == "gpi" and now - r["t"] <= span_s]
    return len(rows) >= 5 and all(abs(r["gamma"]) < 0.04 for r in rows)


def px4_metrics(rows: list[dict], result: dict) -> dict:
    """harness.py's metrics (its GUIDED check replaced by OFFBOARD, main mode 6)."""
    import numpy as np

    m = flight_metrics(rows, result)
    if not m.get("engaged"):
        return m
    st = result["station"]
    gpi = [r for r in rows if r["k"] == "gpi"]
    fit = np.polyfit([r["t"] for r in gpi], [r["tb"] for r in gpi], 1)
    hb = [(float(np.polyval(fit, r["t"])), r["mode"]) for r in rows if r["k"] == "hb"]
    t_engaged = result["series"]["engaged_vehicle_s"]
    offboard_from = next((t for t, mode in hb if main_mode(mode) == MAIN_OFFBOARD and t >= t_engaged), None)
    handback = next((e["t_s"] - st["clock_offset_s"] for e in st.get("events", [])
                     if e["text"].startswith("disengage")), None)
    if handback is None:
        handback = float(np.polyval(fit, result.get("station_exit_s", rows[-1]["t"])))
    m.pop("guided_kept", None)
    m["offboard_from_vehicle_s"] = offboard_from
    m["offboard_kept"] = offboard_from is not None and all(
        main_mode(mode) == MAIN_OFFBOARD for t, mode in hb if offboard_from <= t <= handback - 0.1)
    m["modes_while_engaged"] = sorted({mode for t, mode in hb if t_engaged <= t <= handback})
    return m


def station_command(a, out: Path) -> list[str]:
    sets = []
    for s in a.sets:
        sets += ["--set", s]
    connect = f"udpin:127.0.0.1:{STATION_PORT}"
    if a.scenario == "ident":
        return [sys.executable, "-m", "rps_gcs.ident", "fly", "--config", a.config, "--connect", connect,
                "--out", str(out / "ident"), "--profile-out", str(out / "profile.toml"), "--name", "px4-sih-airplane",
                "--amplitude-g", str(a.amplitude_g), "--engage", *sets]
    return [sys.executable, "-m", "rps_gcs.cli", "--config", a.config, "--connect", connect, "--out", str(out / "gcs"),
            "--duration", str(a.duration), "--engage", "--set", "reference.profile.kind=step", *sets]


def fly(a) -> dict:
    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    rundir = out / "px4"
    shutil.rmtree(rundir, ignore_errors=True)  # fresh parameters every flight
    rundir.mkdir()
    env = {**os.environ, "PX4_SIMULATOR": "sihsim", "PX4_SIM_MODEL": "sihsim_airplane"}
    px4 = subprocess.Popen([os.environ["PX4_BIN"], "-d", "-w", str(rundir), os.environ["PX4_ETC"]], cwd=rundir,
                           env=env, stdout=(out / "px4.out").open("w"), stderr=subprocess.STDOUT,
                           stdin=subprocess.DEVNULL)
    obs = relay = station = None
    result: dict = {"autopilot": "px4-sih-airplane", "scenario": a.scenario, "one_way_ms": a.one_way_ms}
    try:
        obs = Px4Observer(out / "observer.jsonl")
        take_off(obs)
        result["takeoff_done_s"] = obs.now()
        result["mode_before"] = obs.mode
        spec = f"delay {a.one_way_ms}ms"
        relay = start([sys.executable, "-m", "rps_vehicle_emu.link.cli", "--listen", f"udp:127.0.0.1:{VEHICLE_PORT}",
                       "--listen-faces", "vehicle", "--forward", f"udp:127.0.0.1:{STATION_PORT}",
                       "--uplink", spec, "--downlink", spec, "--stats-interval", "0"], out, "netem")
        station = start(station_command(a, out), out, "station")
        result["station_started_s"] = obs.now()
        try:
            station.wait(timeout=a.duration + 90)
        except subprocess.TimeoutExpired:
            result["station_timeout"] = True
        result["station_exit_s"] = obs.now()
        result["station_rc"] = station.returncode
        time.sleep(6.0)  # the mode handed back, and the flight after it
        result["final_mode"] = obs.mode
        result["final_alt_m"] = obs.alt_m
        result["px4_texts"] = [t for _, t in obs.texts[-30:]]
    except Exception as exc:  # the result says what went wrong; the test fails on it
        result["error"] = repr(exc)
        if obs is not None:
            result["px4_texts"] = [t for _, t in obs.texts[-30:]]
    finally:
        stop(station)
        stop(relay)
        if obs is not None:
            obs.close()
        stop(px4, signal.SIGTERM)
    summary_path = out / ("ident" if a.scenario == "ident" else "gcs") / "summary.json"
    if summary_path.exists():
        result["station"] = json.loads(summary_path.read_text())
        try:
            result["metrics"] = px4_metrics(load_rows(out / "observer.jsonl"), result)
        except Exception as exc:  # noqa: BLE001 - reported in the result
            result["metrics_error"] = repr(exc)
    (out / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


def missing_binaries() -> str | None:
    """Why the flight cannot run here, or None."""
    if not os.path.isfile(os.environ.get("PX4_BIN", "")):
        return "PX4_BIN is not set to the px4 binary (build/px4_sitl_sih/bin/px4, ../shared/sitl/PX4.md)"
    if not os.path.isdir(os.environ.get("PX4_ETC", "")):
        return "PX4_ETC is not set to its etc dir (build/px4_sitl_sih/etc)"
    return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", choices=("step", "ident"), required=True)
    ap.add_argument("--one-way-ms", type=int, default=250)
    ap.add_argument("--out", required=True)
    ap.add_argument("--config", default=str(ROOT / "configs" / "gcs_px4_sih.toml"))
    ap.add_argument("--duration", type=float, default=50.0, help="station run [s]")
    ap.add_argument("--amplitude-g", type=float, default=0.1, help="ident: the excitation's amplitude")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    a = ap.parse_args(argv)
    why = missing_binaries()
    if why:
        print(f"px4_harness: {why}", file=sys.stderr)
        return 2
    return run_in_private_netns("px4_harness", __file__, argv, lambda: fly(a))


if __name__ == "__main__":
    sys.exit(main())
