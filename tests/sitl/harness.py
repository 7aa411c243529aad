"""One ArduPlane SITL flight flown by rps-gcs (or rps-ident) through rps-netem, measured by an
independent observer on SITL's own, undelayed TCP port.

    python tests/sitl/harness.py --scenario step --one-way-ms 250 --out DIR [--config F] [--set K=V ...]

Scenarios: ``step``, ``doublet``, ``sweep`` (the station flies the profile), ``kill`` (the station is
SIGKILLed mid-flight), ``ident`` (rps-ident flies its excitation and writes a profile).

SITL binds 0.0.0.0, so the whole flight runs in a private network namespace: the script re-runs
itself under ``unshare -n`` (root) unless it already is in one. Every wait is bounded. Needs
ARDUPLANE_BIN (the binary) and ARDUPLANE_DEFAULTS (plane.parm). Writes DIR/result.json: the
observer's log summary, the metrics the SITL tests assert on, and the station's summary.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

ROOT = Path(__file__).resolve().parents[2]
GUIDED, LOITER, TAKEOFF = 15, 12, 13
STATION_PORT, VEHICLE_PORT = 14550, 14551
TAKEOFF_ALT_M = 100.0
STALL_TEST_AIRSPEED_MIN = 21.0  # the stall scenario: the guard, 23 m/s, lies above the 22 m/s cruise
EXTRA_DEFAULTS = """\
# rps SITL tests: fast serial links (a UDP port at 57600 baud throttles telemetry)
SERIAL0_BAUD 921
SERIAL1_BAUD 921
SERIAL1_PROTOCOL 2
"""


SERIAL_BAUD = 57600


class SerialLink:
    """Two pseudo-terminals joined by socat (apt-get install socat): SITL opens one as its SERIAL1
    device (``vehicle_device``), the station the other (``station_connection``)."""

    def __init__(self, where: Path, timeout_s: float = 10.0):
        where.mkdir(parents=True, exist_ok=True)
        ends = (where / "vehicle", where / "station")
        self.p = subprocess.Popen(["socat", "-d", "-d", *(f"pty,raw,echo=0,link={e}" for e in ends)],
                                  stdout=(where / "socat.log").open("w"), stderr=subprocess.STDOUT)
        deadline = time.monotonic() + timeout_s
        while not all(e.exists() for e in ends) and time.monotonic() < deadline and self.p.poll() is None:
            time.sleep(0.05)
        if not all(e.exists() for e in ends):
            self.close()
            raise RuntimeError(f"socat made no pty pair: {(where / 'socat.log').read_text()}")
        self.vehicle_device = os.path.realpath(ends[0])  # /dev/pts/N: SITL's uart: takes a device path
        self.station_connection = f"serial:{ends[1]}:{SERIAL_BAUD}"

    def close(self) -> None:
        stop(self.p, signal.SIGTERM)


def in_private_netns() -> bool:
    """True when the only network interface is loopback (``unshare -n``). /proc/net/dev is per
    namespace (/sys/class/net is not, unless sysfs is remounted)."""
    try:
        lines = Path("/proc/net/dev").read_text().splitlines()[2:]
    except OSError:
        return False
    return [ln.split(":")[0].strip() for ln in lines] == ["lo"]


class Observer:
    """The ground truth: SITL's SERIAL0 (TCP 5760, no delay), read in a thread. ``url`` and
    ``heartbeat_before_heard`` let another autopilot's observer reuse it (px4_harness.py: a UDP
    port it can only answer once the autopilot has spoken)."""

    def __init__(self, log_path: Path, url: str = "tcp:127.0.0.1:5760", heartbeat_before_heard: bool = True):
        from pymavlink import mavutil

        self.m = None
        self.heartbeat_before_heard = heartbeat_before_heard
        deadline = time.monotonic() + 30.0
        while self.m is None:  # SITL opens 5760 a moment after it starts
            try:
                self.m = mavutil.mavlink_connection(url, source_system=250, source_component=191)
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        self.rows: list[dict] = []
        self.mode: int | None = None
        self.armed = False
        self.alt_m = float("nan")
        self.airspeed = float("nan")
        self.texts: list[tuple[float, str]] = []
        self.stop = threading.Event()
        self.log = log_path.open("w")
        self.t0 = time.monotonic()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        last_hb = 0.0
        while not self.stop.is_set():
            now = time.monotonic()
            if now - last_hb > 1.0 and (self.heartbeat_before_heard or self.mode is not None):
                self.m.mav.heartbeat_send(6, 8, 0, 0, 4)  # GCS, INVALID autopilot: keeps GCS failsafe quiet
                last_hb = now
            msg = self.m.recv_match(blocking=True, timeout=0.2)
            if msg is None:
                continue
            row = self._row(now, msg)
            if row is not None:
                self.rows.append(row)
                self.log.write(json.dumps(row) + "\n")

    def _row(self, now: float, m) -> dict | None:
        kind = m.get_type()
        t = now - self.t0
        if kind == "HEARTBEAT" and m.get_srcSystem() == 1 and m.type != 6:
            self.mode, self.armed = m.custom_mode, bool(m.base_mode & 128)
            return {"t": t, "k": "hb", "mode": m.custom_mode, "armed": self.armed}
        if kind == "GLOBAL_POSITION_INT":
            vx, vy, vz = m.vx * 0.01, m.vy * 0.01, m.vz * 0.01
            self.alt_m = m.relative_alt * 1e-3
            return {"t": t, "k": "gpi", "tb": m.time_boot_ms * 1e-3, "alt": self.alt_m,
                    "gamma": math.atan2(-vz, math.hypot(vx, vy))}
        if kind == "VFR_HUD":
            self.airspeed = m.airspeed
            return {"t": t, "k": "hud", "V": m.airspeed, "thr": m.throttle}
        if kind == "SCALED_IMU":
            return {"t": t, "k": "imu", "tb": m.time_boot_ms * 1e-3, "nz": -m.zacc / 1000.0}
        if kind == "ATTITUDE":
            return {"t": t, "k": "att", "tb": m.time_boot_ms * 1e-3, "pitch": m.pitch, "roll": m.roll}
        if kind == "NAV_CONTROLLER_OUTPUT":
            return {"t": t, "k": "nav", "nav_pitch_deg": m.nav_pitch}
        if kind == "STATUSTEXT":
            self.texts.append((t, m.text))
            return {"t": t, "k": "text", "text": m.text}
        return None

    def now(self) -> float:
        return time.monotonic() - self.t0

    def command(self, cmd: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.m.mav.command_long_send(1, 1, cmd, 0, *p)

    def set_mode(self, mode: int) -> None:
        self.command(176, 1, mode)  # MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED

    def request_streams(self, rate_hz: float) -> None:
        for msg_id in (33, 74, 26, 30, 62):  # GPI, VFR_HUD, SCALED_IMU, ATTITUDE, NAV_CONTROLLER_OUTPUT
            self.command(511, msg_id, 1e6 / rate_hz)

    def wait(self, what: str, cond, timeout_s: float, poll_s: float = 0.2, every=None) -> None:
        deadline = time.monotonic() + timeout_s
        while not cond():
            if time.monotonic() > deadline:
                raise TimeoutError(f"observer: {what} not within {timeout_s:.0f} s "
                                   f"(mode {self.mode}, armed {self.armed}, alt {self.alt_m:.1f} m; "
                                   f"last texts {[t for _, t in self.texts[-5:]]})")
            if every is not None:
                every()
            time.sleep(poll_s)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=2.0)
        self.log.close()
        self.m.close()


def take_off(obs: Observer) -> None:
    obs.wait("first heartbeat", lambda: obs.mode is not None, 30)
    obs.request_streams(20.0)
    obs.m.mav.param_set_send(1, 1, b"TKOFF_ALT", TAKEOFF_ALT_M, 9)
    last = [0.0]

    def arm_attempt():
        if time.monotonic() - last[0] > 2.0:  # EKF3 takes ~20 s to use GPS; arming is refused before
            last[0] = time.monotonic()
            obs.set_mode(TAKEOFF)
            obs.command(400, 1)  # MAV_CMD_COMPONENT_ARM_DISARM
    obs.wait("armed", lambda: obs.armed, 120, every=arm_attempt)
    obs.wait(f"climb to {TAKEOFF_ALT_M - 8:.0f} m", lambda: obs.alt_m > TAKEOFF_ALT_M - 8, 120)
    obs.set_mode(LOITER)
    obs.wait("LOITER", lambda: obs.mode == LOITER, 15, every=lambda: obs.set_mode(LOITER))
    obs.wait("a level loiter", lambda: _level_for(obs, 3.0), 60)


def _level_for(obs: Observer, span_s: float) -> bool:
    """The climb from the take-off is over: |gamma| < 0.04 rad for the last span_s."""
    now = obs.now()
    rows = [r for r in obs.rows[-400:] if r["k"] == "gpi" and now - r["t"] <= span_s]
    return len(rows) >= 5 and all(abs(r["gamma"]) < 0.04 for r in rows)


def start(cmd: list[str], out: Path, name: str) -> subprocess.Popen:
    return subprocess.Popen(cmd, stdout=(out / f"{name}.out").open("w"), stderr=subprocess.STDOUT, cwd=ROOT)


def stop(p: subprocess.Popen | None, sig=signal.SIGINT, timeout_s: float = 15.0) -> None:
    if p is None or p.poll() is not None:
        return
    p.send_signal(sig)
    try:
        p.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait(timeout=5)


def fly(a) -> dict:
    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    scratch = out / "sitl"
    scratch.mkdir(exist_ok=True)
    extra = scratch / "rps-extra.parm"
    pty = SerialLink(out / "pty") if a.serial else None  # SITL's SERIAL1 on a pty, the station on its pair
    extra.write_text(EXTRA_DEFAULTS.replace("SERIAL1_BAUD 921", "SERIAL1_BAUD 57") if pty else EXTRA_DEFAULTS)
    binary, defaults = os.environ["ARDUPLANE_BIN"], os.environ["ARDUPLANE_DEFAULTS"]
    serial1 = f"uart:{pty.vehicle_device}:{SERIAL_BAUD}" if pty else f"udpclient:127.0.0.1:{VEHICLE_PORT}"
    sitl = subprocess.Popen([binary, "--model", "plane", "--speedup", "1", "--defaults", f"{defaults},{extra}",
                             "-I0", "--wipe", "--serial1", serial1],
                            cwd=scratch, stdout=(out / "sitl.out").open("w"), stderr=subprocess.STDOUT)
    obs = relay = station = None
    result: dict = {"scenario": a.scenario, "one_way_ms": a.one_way_ms, "station_kind": a.station,
                    "serial1": serial1}
    try:
        obs = Observer(out / "observer.jsonl")
        take_off(obs)
        result["takeoff_done_s"] = obs.now()
        spec = a.netem or f"delay {a.one_way_ms}ms"
        relay = None if pty else start(
            [sys.executable, "-m", "rps_vehicle_emu.link.cli", "--listen", f"udp:127.0.0.1:{VEHICLE_PORT}",
             "--listen-faces", "vehicle", "--forward", f"udp:127.0.0.1:{STATION_PORT}",
             "--uplink", spec, "--downlink", spec, "--stats-interval", "0"], out, "netem")
        if pty:
            a.connect = pty.station_connection
        if a.scenario == "stall":  # AIRSPEED_MIN just under cruise: the guard (+2 m/s) sits above it
            obs.m.mav.param_set_send(1, 1, b"AIRSPEED_MIN", STALL_TEST_AIRSPEED_MIN, 9)
            time.sleep(1.0)
        station = start(station_command(a, out), out, "station")
        t_start = obs.now()
        result["station_started_s"] = t_start
        if a.scenario == "kill":
            obs.wait("GUIDED", lambda: obs.mode == GUIDED, 40)
            time.sleep(a.kill_after_s)
            result["killed_mode"] = obs.mode
            station.send_signal(signal.SIGKILL)
            result["kill_s"] = obs.now()
            time.sleep(12.0)
        else:
            try:
                station.wait(timeout=a.duration + 60)
            except subprocess.TimeoutExpired:
                result["station_timeout"] = True
            result["station_exit_s"] = obs.now()
            result["station_rc"] = station.returncode
            time.sleep(6.0)  # the mode handed back, and the flight after it
        result["final_mode"] = obs.mode
        result["final_alt_m"] = obs.alt_m
    except Exception as exc:  # the result says what went wrong; the test fails on it
        result["error"] = repr(exc)
    finally:
        stop(station, signal.SIGKILL if a.scenario == "kill" else signal.SIGINT)
        stop(relay)
        if obs is not None:
            obs.close()
        stop(sitl, signal.SIGTERM)
        if pty is not None:
            pty.close()
    summary_path = out / ("ident" if a.scenario == "ident" else "gcs") / "summary.json"
    if summary_path.exists():
        result["station"] = json.loads(summary_path.read_text())
        try:
            result["metrics"] = flight_metrics(load_rows(out / "observer.jsonl"), result)
        except Exception as exc:  # noqa: BLE001 - reported in the result
            result["metrics_error"] = repr(exc)
    (out / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


def load_rows(path: Path) -> list[dict]:
    return [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]


def reference_series(summary: dict):
    """The station's prefiltered reference, rebuilt from its summary: (station time, gamma_ref).
    It starts at rest on the flight-path angle the station found at engagement and holds it until
    the profile starts (rps_gcs.session.pilot_seat), as the station flew it."""
    import numpy as np

    from rps_gcs.pilot.reference import Prefilter, PrefilterParams, ProfileParams, raw_command

    ref = summary["reference"]
    profile, pre = ProfileParams(**ref["profile"]), PrefilterParams(**ref["prefilter"])
    dt = 1.0 / summary["control_rate_hz"]
    duration = summary["profile_duration_s"]
    pf = Prefilter(pre, dt)
    found = summary.get("found_gamma_rad") or 0.0  # the PI baseline takes over at 0
    pf.state[:] = (found, 0.0)
    tau = np.arange(0.0, duration + 1e-9, dt)
    out = np.empty_like(tau)
    for k, t in enumerate(tau):
        out[k] = pf.x_c
        pf.step(found if t < profile.start_s or profile.kind == "hold" else raw_command(profile, t))
    return summary["engaged_at_s"] + tau, out


def flight_metrics(rows: list[dict], result: dict) -> dict:
    """What the SITL tests assert, from the observer's undelayed log (the ground truth) and the
    station's reference; windows on the vehicle's clock (time_boot_ms)."""
    import numpy as np

    st = result["station"]
    if st.get("engaged_at_s") is None or st.get("clock_offset_s") is None:
        return {"engaged": False}
    gpi = [r for r in rows if r["k"] == "gpi"]
    t_obs = np.array([r["t"] for r in gpi])
    tb = np.array([r["tb"] for r in gpi])
    obs_to_vehicle = np.polyfit(t_obs, tb, 1)  # the observer's clock -> the vehicle's (undelayed TCP)
    to_v = lambda t: np.polyval(obs_to_vehicle, t)  # noqa: E731
    t_ref_station, gamma_ref = reference_series(st)
    t_ref = t_ref_station - st["clock_offset_s"]  # offset = station - vehicle
    end = t_ref[-1]
    last = (tb >= end - 10.0) & (tb <= end)
    gamma = np.array([r["gamma"] for r in gpi])
    err = gamma[last] - np.interp(tb[last], t_ref, gamma_ref)
    imu = [r for r in rows if r["k"] == "imu" and end - 10.0 <= r["tb"] <= end]
    nz = np.array([r["nz"] for r in imu])
    hud = [r for r in rows if r["k"] == "hud"]
    t_hud = to_v(np.array([r["t"] for r in hud]))
    V = np.array([r["V"] for r in hud])
    inside = (t_hud >= end - 10.0) & (t_hud <= end)
    engaged = (tb >= t_ref[0]) & (tb <= end)
    v_trim = (st.get("speed_hold") or {}).get("V_trim_mps")
    hb = [(float(to_v(r["t"])), r["mode"]) for r in rows if r["k"] == "hb"]
    guided_from = next((t for t, m in hb if m == 15 and t >= t_ref[0]), None)
    exit_v = to_v(result["station_exit_s"]) if "station_exit_s" in result else None
    # GUIDED from its confirmation to the station's own hand-back (its event, on the vehicle clock)
    handback = next((e["t_s"] - st["clock_offset_s"] for e in st.get("events", [])
                     if e["text"].startswith("disengage")), exit_v if exit_v is not None else end)
    kept = guided_from is not None and all(m == 15 for t, m in hb if guided_from <= t <= handback - 0.1)
    after = [m for t, m in hb if exit_v is not None and exit_v + 0.5 <= t <= exit_v + 6.0]
    series = {"tb": tb[engaged].tolist(), "gamma": gamma[engaged].tolist(),
              "gamma_ref": np.interp(tb[engaged], t_ref, gamma_ref).tolist(),
              "alt": [r["alt"] for r, e in zip(gpi, engaged) if e],
              "t_hud": t_hud[(t_hud >= t_ref[0]) & (t_hud <= end)].tolist(),
              "V": V[(t_hud >= t_ref[0]) & (t_hud <= end)].tolist(),
              "imu_tb": [r["tb"] for r in rows if r["k"] == "imu" and t_ref[0] <= r["tb"] <= end],
              "nz": [r["nz"] for r in rows if r["k"] == "imu" and t_ref[0] <= r["tb"] <= end],
              "engaged_vehicle_s": float(t_ref[0])}
    m = {"engaged": True,
         "mean_abs_error_last_10s_rad": float(np.mean(np.abs(err))) if err.size else None,
         # the steady offset: the signed mean (the absolute one above carries SITL's sensor noise)
         "mean_error_last_10s_rad": float(np.mean(err)) if err.size else None,
         "max_abs_error_last_10s_rad": float(np.max(np.abs(err))) if err.size else None,
         "iae_rad_s": float(np.trapezoid(np.abs(gamma[engaged] - np.interp(tb[engaged], t_ref, gamma_ref)),
                                         tb[engaged])),
         "nz_peak_to_peak_last_10s_g": float(np.ptp(nz)) if nz.size else None,
         "airspeed_trim_mps": v_trim,
         "airspeed_min_mps": float(V[engaged_hud(t_hud, t_ref[0], end)].min()),
         "airspeed_max_mps": float(V[engaged_hud(t_hud, t_ref[0], end)].max()),
         "airspeed_last_10s": [float(V[inside].min()), float(V[inside].max())] if inside.any() else None,
         "altitude_min_m": float(np.min([r["alt"] for r, e in zip(gpi, engaged) if e])),
         "guided_kept": kept, "mode_after_exit": after[-1] if after else None,
         "samples_last_10s": int(err.size)}
    start = t_ref[0] + st["reference"]["profile"]["start_s"]
    win = (tb >= start) & (tb <= start + 30.0)
    e_win = gamma[win] - np.interp(tb[win], t_ref, gamma_ref)
    m["iae_30s_after_manoeuvre_start_rad_s"] = float(np.trapezoid(np.abs(e_win), tb[win]))
    # the same of the error averaged over 1 s: SITL's gamma (EKF velocity) wanders +-0.003 rad
    # at a few Hz, which alone is ~0.05 rad s over 30 s whatever flies
    m["iae_30s_1s_mean_rad_s"] = float(np.trapezoid(np.abs(moving_mean(tb[win], e_win, 1.0)), tb[win]))
    # from the station flying pitch (after the roll-out, when its reference restarts) to the manoeuvre
    took = st.get("found_at_s")
    took_v = took - st["clock_offset_s"] if took is not None else t_ref[0]
    m["pitch_taken_after_engaging_s"] = float(took_v - t_ref[0])
    pre = (tb >= took_v) & (tb < start)
    pre_err = np.abs(gamma[pre] - np.interp(tb[pre], t_ref, gamma_ref))
    m["max_abs_error_before_manoeuvre_rad"] = float(pre_err.max()) if pre_err.size else None
    m["iae_before_manoeuvre_rad_s"] = float(np.trapezoid(pre_err, tb[pre])) if pre_err.size > 1 else None
    m["found_gamma_rad"] = st.get("found_gamma_rad")
    if "kill_s" in result:
        m.update(kill_metrics(rows, result))
    result["series"] = series
    return m


def moving_mean(t, x, span_s: float):
    """The centred moving mean of x over span_s (samples at times t, not evenly spaced)."""
    import numpy as np

    c = np.concatenate([[0.0], np.cumsum(x)])
    lo = np.searchsorted(t, t - 0.5 * span_s)
    hi = np.searchsorted(t, t + 0.5 * span_s, side="right")
    return (c[hi] - c[lo]) / np.maximum(hi - lo, 1)


def engaged_hud(t_hud, t0, t1):
    return (t_hud >= t0) & (t_hud <= t1)


def kill_metrics(rows: list[dict], result: dict) -> dict:
    """When ArduPlane took pitch back after the station died: nav_pitch (NAV_CONTROLLER_OUTPUT)
    stops being the last forced value and becomes its own (TECS)."""
    t_kill = result["kill_s"]
    nav = [(r["t"], r["nav_pitch_deg"]) for r in rows if r["k"] == "nav"]
    before = [p for t, p in nav if t_kill - 1.0 <= t <= t_kill]
    forced = before[-1] if before else None
    back = next((t for t, p in nav if t > t_kill and forced is not None and abs(p - forced) > 0.5), None)
    alts = [r["alt"] for r in rows if r["k"] == "gpi" and r["t"] >= t_kill]
    modes = [r["mode"] for r in rows if r["k"] == "hb" and r["t"] >= t_kill]
    return {"pitch_taken_back_after_s": (back - t_kill) if back is not None else None,
            "forced_nav_pitch_deg": forced, "altitude_min_after_kill_m": min(alts) if alts else None,
            "modes_after_kill": sorted(set(modes))}


def station_command(a, out: Path) -> list[str]:
    sets = []
    for s in a.sets:
        sets += ["--set", s]
    if a.scenario == "ident":
        return [sys.executable, "-m", "rps_gcs.ident", "fly", "--config", a.config, "--connect",
                a.connect, "--out", str(out / "ident"), "--profile-out",
                str(out / "profile.toml"), "--engage", *sets]
    kind = a.scenario if a.scenario in ("doublet", "sweep") else "step"
    if a.station == "pi":  # the baseline of docs/real-autopilot.md (bench/pi_station.py)
        return [sys.executable, str(ROOT / "bench" / "pi_station.py"), "--connect", a.connect,
                "--out", str(out / "gcs"), "--duration", str(a.duration), "--kind", kind, "--kp", str(a.pi_kp),
                "--ki", str(a.pi_ki), *(["--speed-hold", a.config] if a.pi_speed_hold else [])]
    profile = [f"reference.profile.kind={kind}"]
    for s in profile:
        sets += ["--set", s]
    return [sys.executable, "-m", "rps_gcs.cli", "--config", a.config, "--connect", a.connect,
            "--out", str(out / "gcs"), "--duration", str(a.duration), "--engage", *sets]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", choices=("step", "doublet", "sweep", "kill", "ident", "stall"), required=True)
    ap.add_argument("--one-way-ms", type=int, default=250)
    ap.add_argument("--out", required=True)
    ap.add_argument("--config", default=str(ROOT / "configs" / "gcs_arduplane.toml"))
    ap.add_argument("--duration", type=float, default=50.0, help="station run [s]")
    ap.add_argument("--kill-after-s", type=float, default=12.0)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--station", choices=("rps", "pi"), default="rps", help="rps-gcs, or the plain PI baseline")
    ap.add_argument("--pi-kp", type=float, default=0.3, help="the baseline's Kp (bench/pi_tuning.py per delay)")
    ap.add_argument("--pi-ki", type=float, default=0.3, help="the baseline's Ki")
    ap.add_argument("--pi-speed-hold", action="store_true", help="the baseline's thrust from --config's airspeed hold")
    ap.add_argument("--netem", help='the rps-netem spec each way (default "delay <one-way-ms>ms")')
    ap.add_argument("--serial", action="store_true",
                    help="SITL's SERIAL1 on a pty at 57600 baud (--serial1 uart:), the station on its socat pair; "
                         "no rps-netem (--one-way-ms is not flown)")
    a = ap.parse_args(argv)
    a.connect = f"udpin:127.0.0.1:{STATION_PORT}"
    for var in ("ARDUPLANE_BIN", "ARDUPLANE_DEFAULTS"):
        if not os.path.exists(os.environ.get(var, "")):
            print(f"harness: {var} is not set to an existing file", file=sys.stderr)
            return 2
    return run_in_private_netns("harness", __file__, argv, lambda: fly(a))


def run_in_private_netns(name: str, script: str, argv: list[str] | None, flight) -> int:
    """Re-run ``script`` under ``unshare -n`` (loopback only) unless already there; then fly."""
    if not in_private_netns():
        if os.environ.get("RPS_SITL_INNER"):
            print(f"{name}: unshare -n did not give a private network namespace", file=sys.stderr)
            return 2
        if os.geteuid() != 0:
            print(f"{name}: needs root for a private network namespace (SITL binds 0.0.0.0)", file=sys.stderr)
            return 2
        inner = " ".join(_quote(x) for x in [sys.executable, script, *(argv if argv is not None else sys.argv[1:])])
        return subprocess.call(["unshare", "-n", "sh", "-c", f"ip link set lo up && exec {inner}"],
                               env={**os.environ, "RPS_SITL_INNER": "1"})
    r = flight()
    print(json.dumps({k: v for k, v in r.items() if k not in ("station", "series")}))
    return 0 if "error" not in r else 1


def _quote(s: str) -> str:
    import shlex

    return shlex.quote(s)


if __name__ == "__main__":
    sys.exit(main())
