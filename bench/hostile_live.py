"""Issue 11, "Done when": the hostile cases run live through the real processes on 127.0.0.1.

    nice -n 10 .venv/bin/python bench/hostile_live.py --out out/hostile_live

Cases (each a few real processes, never more than 3 of ours at once besides this script):
  a) replay: signed SET_ATTITUDE_TARGET frames copied from a gcs.tlog are replayed at a signed
     rps-emu on fresh TCP connections (tcpin), over UDP from another port, and into restarted
     emulators (UDP and TCP); a restart with ``--signing-state none`` is the control that shows
     the measurement would see an accepted replay.
  b) spoofed time: LOCAL_POSITION_NED + HIGHRES_IMU pairs (sysid 1) stamped +0.5 s and +0.9 s
     ahead of the newest real sample, 10 Hz, into an unsigned udpin rps-gcs flying the emulator.
  c) floods: 57 000 stranger PARAM_SETs in 30 s at the emulator (station listening); 12 s of
     65 000-byte random datagrams at rps-netem (`delay 1s limit 20000`) and then at rps-emu
     (its uplink `delay 1s limit 20000`). RSS sampled with psutil; SIGINT answer time measured.
  d) every frame the emulator and the station sent in b) and c) (a capture relay between them,
     and the station's gcs.tlog of every flight) scanned for non-finite float fields.

Every loop is bounded in count and in time. Prints the JSON of measured outcomes and writes it
to OUT/hostile_live.json.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
import psutil
from pymavlink.dialects.v20 import common as mv

from rps_gcs.mavlink.finite import has_non_finite_field

from _repo import ROOT  # the repository root, put on sys.path: tests.support
from tests.support.procs import (HOST, emu_ready_port, emu_stats, free_port, start_emu, start_gcs,
                                 start_netem, stop, summary, wait_bound, wait_exit)

SET_ATTITUDE_TARGET_ID = 82
SIGINT_WAIT_S = 15.0  # a process that has not exited this long after its SIGINT is killed (None)


# ------------------------------------------------------------------------------ processes
# (tests/support/procs.py starts and stops them; these are this bench's settings for them)
def emu(log: Path, gcs: str, duration_s: float, *extra: str, uplink: str = "delay 250ms",
        downlink: str = "delay 250ms") -> subprocess.Popen:
    """rps-emu with its config's seed and no periodic stats lines (unless ``extra`` sets them)."""
    return start_emu(log, gcs, duration_s, uplink, downlink, None, extra=("--set", "stats.interval_s=0", *extra),
                     cwd=ROOT)


def gcs(out: Path, connect: str, duration_s: float, *extra: str) -> subprocess.Popen:
    """rps-gcs without a viewer."""
    return start_gcs(out, connect, duration_s, extra=("--viewer", "none", *extra), cwd=ROOT)


def sigint_and_time(*procs: subprocess.Popen) -> dict[str, float | None]:
    """SIGINT each; seconds until it exited, by name (None: killed after SIGINT_WAIT_S)."""
    return stop(*procs, timeout_s=SIGINT_WAIT_S)


def exit_stats(log: Path) -> dict:
    return emu_stats(log) or {}


def netem_stats(log: Path) -> dict | None:
    lines = [ln for ln in log.read_text().splitlines() if ln.startswith("{")]
    return json.loads(lines[-1]) if lines else None


def emu_stats_lines(log: Path) -> list[dict]:
    return [json.loads(ln) for ln in log.read_text().splitlines() if ln.startswith("{") and '"stats"' in ln]


def last_overruns(log: Path) -> int | None:
    lines = emu_stats_lines(log)
    return lines[-1]["overruns"] if lines else None


def stats_gap(log: Path) -> float | None:
    """Longest gap between the emulator's 1 s stats lines: how long its loop stalled."""
    t = [ln["t_s"] for ln in emu_stats_lines(log)]
    return round(max(b - a for a, b in zip(t, t[1:])), 2) if len(t) > 1 else None


# ------------------------------------------------------------------------------ frames
def split_frames(buf: bytes, limit: int = 2_000_000) -> list[bytes]:
    """MAVLink frames in a byte string (v1 or v2, signed or not); bounded in count."""
    out, i, n = [], 0, len(buf)
    for _ in range(limit):
        if i >= n:
            break
        b = buf[i]
        if b == 0xFD and i + 3 <= n:
            ln = 12 + buf[i + 1] + (13 if buf[i + 2] & 1 else 0)
        elif b == 0xFE and i + 2 <= n:
            ln = 8 + buf[i + 1]
        else:
            i += 1
            continue
        out.append(buf[i:i + ln])
        i += ln
    return out


def tlog_frames(path: Path) -> list[bytes]:
    """Each gcs.tlog record: 8-byte big-endian µs stamp + one frame."""
    data = path.read_bytes() if path.exists() else b""
    out, i = [], 0
    for _ in range(5_000_000):
        if i + 8 + 3 > len(data):
            break
        i += 8
        b = data[i]
        ln = (12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)) if b == 0xFD else 8 + data[i + 1]
        out.append(data[i:i + ln])
        i += ln
    return out


def msgid(frame: bytes) -> int:
    return frame[7] | frame[8] << 8 | frame[9] << 16 if frame[0] == 0xFD else frame[5]


class Scanner:
    """Parses frames and counts the ones with a non-finite float field."""

    def __init__(self):
        self.mav = mv.MAVLink(None, 0, 0)
        self.mav.robust_parsing = True
        self.frames = 0
        self.non_finite = 0
        self.bad = 0
        self.examples: list[str] = []

    def scan(self, data: bytes) -> list:
        msgs = []
        for m in self.mav.parse_buffer(data) or []:
            if m.get_type() == "BAD_DATA":
                self.bad += 1
                continue
            self.frames += 1
            if has_non_finite_field(m):
                self.non_finite += 1
                if len(self.examples) < 5:
                    self.examples.append(str(m))
            msgs.append(m)
        return msgs

    def result(self) -> dict:
        return {"frames": self.frames, "non_finite": self.non_finite, "unparsed": self.bad,
                "examples": self.examples}


def scan_tlog(path: Path) -> dict:
    s = Scanner()
    for fr in tlog_frames(path):
        s.scan(fr)
    return s.result()


# ------------------------------------------------------------------------------ tap + spoofer
class Tap(threading.Thread):
    """A capture relay: the emulator (udpout) sends here, the station (udpin) is sent to from
    here and replies here. Every frame both ways is scanned; the newest real telemetry stamp
    is kept for the spoofer (an attacker who can see the downlink)."""

    def __init__(self, station_port: int, max_s: float):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((HOST, 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.station = (HOST, station_port)
        self.vehicle: tuple | None = None
        self.max_s = max_s
        self.stop_evt = threading.Event()
        self.from_vehicle = Scanner()
        self.from_station = Scanner()
        self.t_vehicle_s: float | None = None  # newest real sample's vehicle time
        self.lock = threading.Lock()

    def run(self) -> None:
        t_end = time.monotonic() + self.max_s
        for _ in range(int(self.max_s * 20_000)):
            if self.stop_evt.is_set() or time.monotonic() > t_end:
                break
            try:
                data, addr = self.sock.recvfrom(70_000)
            except socket.timeout:
                continue
            except OSError:
                break
            if addr == self.station:
                self.from_station.scan(data)
                if self.vehicle is not None:
                    self.sock.sendto(data, self.vehicle)
            else:
                self.vehicle = addr
                for m in self.from_vehicle.scan(data):
                    kind = m.get_type()
                    if kind == "LOCAL_POSITION_NED":
                        with self.lock:
                            self.t_vehicle_s = max(self.t_vehicle_s or 0.0, m.time_boot_ms * 1e-3)
                self.sock.sendto(data, self.station)
        self.sock.close()


def spoof(tap: Tap, station_port: int, ahead_s: float, rate_hz: float, duration_s: float) -> dict:
    """Pairs stamped ahead_s after the newest real sample (sysid 1, from another port): a
    pull-up (gamma 0.3 rad) at 3 g, which would move the station's predictor if taken."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mav = mv.MAVLink(None, 1, 1)
    sent = 0
    t_end = time.monotonic() + duration_s
    for k in range(int(duration_s * rate_hz) + 1):
        with tap.lock:
            t_v = tap.t_vehicle_s
        if t_v is not None:
            t = t_v + ahead_s
            ms, us = int(round(t * 1e3)), int(round(t * 1e6))
            for msg in (mv.MAVLink_local_position_ned_message(ms, 0, 0, -3000, 234.0, 0, -72.7),
                        mv.MAVLink_highres_imu_message(us, 0, 0, -3 * 9.80665, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)):
                sock.sendto(msg.pack(mav), (HOST, station_port))
                mav.seq = (mav.seq + 1) % 256
            sent += 1
        if time.monotonic() >= t_end:
            break
        time.sleep(1.0 / rate_hz)
    sock.close()
    return {"pairs_sent": sent, "ahead_s": ahead_s, "rate_hz": rate_hz}


# ------------------------------------------------------------------------------ RSS
class RssSampler(threading.Thread):
    def __init__(self, procs: list[subprocess.Popen], period_s: float, max_s: float):
        super().__init__(daemon=True)
        self.procs = procs
        self.period_s = period_s
        self.max_s = max_s
        self.phase = "before"
        self.samples: list[tuple[float, str, str, float]] = []  # (t, phase, name, MiB)
        self.stop_evt = threading.Event()
        self.t0 = time.monotonic()

    def run(self) -> None:
        for _ in range(int(self.max_s / self.period_s) + 1):
            if self.stop_evt.is_set() or time.monotonic() - self.t0 > self.max_s:
                break
            for p in self.procs:
                try:
                    mib = psutil.Process(p.pid).memory_info().rss / 2**20
                except psutil.Error:
                    continue
                self.samples.append((time.monotonic() - self.t0, self.phase, p.name, mib))
            time.sleep(self.period_s)

    def table(self) -> dict:
        out: dict[str, dict] = {}
        for _, phase, name, mib in self.samples:
            d = out.setdefault(name, {}).setdefault(phase, [])
            d.append(mib)
        return {name: {phase: {"first": round(v[0], 1), "max": round(max(v), 1), "last": round(v[-1], 1)}
                       for phase, v in phases.items()} for name, phases in out.items()}


# ------------------------------------------------------------------------------ a) replays
def send_tcp(port: int, frames: list[bytes], hold_s: float) -> int:
    """One fresh TCP connection: send the frames, keep it open hold_s (the emulator's uplink
    model delays them; a closed channel's queue is dropped), draining what the vehicle sends."""
    s = socket.create_connection((HOST, port), timeout=5)
    s.sendall(b"".join(frames))
    s.settimeout(0.1)
    t_end = time.monotonic() + hold_s
    for _ in range(int(hold_s / 0.05) + 100):
        if time.monotonic() > t_end:
            break
        try:
            if not s.recv(65536):
                break
        except socket.timeout:
            pass
        except OSError:
            break
    s.close()
    return len(frames)


def send_udp(port: int, frames: list[bytes], gap_s: float = 0.001) -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for fr in frames:
        s.sendto(fr, (HOST, port))
        time.sleep(gap_s)
    s.close()
    return len(frames)


def sat_frames(tlog: Path) -> list[bytes]:
    return [f for f in tlog_frames(tlog) if f[0] == 0xFD and msgid(f) == SET_ATTITUDE_TARGET_ID]


def frame_age_s(frame: bytes) -> float | None:
    """Seconds between a signed frame's signing timestamp and now (signing's window is 60 s)."""
    from rps_gcs.mavlink import signing

    ts = signing.signed_timestamp(frame)
    return None if ts is None else round(signing.timestamp_10us(time.time()) * 1e-5 - ts * 1e-5, 1)


def core_of(stats: dict) -> dict:
    c = stats.get("core", {})
    return {"commands_accepted": c.get("commands_accepted"), "commands_rejected": c.get("commands_rejected"),
            "signing": c.get("signing")}


def case_replay(base: Path) -> dict:
    key = base / "key.txt"
    key.parent.mkdir(parents=True, exist_ok=True)
    key.write_text("hostile live replay key\n")
    key.chmod(0o600)  # a key others can read is refused (issue 28)
    state = base / "key.streams.json"
    sign = ("--signing-key-file", str(key))
    res: dict = {}

    # a1: station over TCP to a tcpin emulator; its frames replayed on 3 fresh connections
    pt = free_port("tcp")
    e = emu(base / "a1_emu.log", f"tcpin:{HOST}:{pt}", 40, *sign, "--signing-state", str(state))
    wait_bound(e, pt, "tcp")
    g = gcs(base / "a1_gcs", f"tcp:{HOST}:{pt}", 9.0, *sign)
    time.sleep(6.0)
    copied = sat_frames(base / "a1_gcs" / "gcs.tlog")
    replayed = sum(send_tcp(pt, copied, 1.2) for _ in range(3))
    wait_exit(g, 30)
    sigint_and_time(e)
    st, sent = exit_stats(base / "a1_emu.log"), len(sat_frames(base / "a1_gcs" / "gcs.tlog"))
    c = core_of(st)
    res["tcp_fresh_connections"] = {
        "station_sent": sent, "replayed": replayed, "connections": 3, **c,
        "accepted_replays": max(0, (c["commands_accepted"] or 0) - sent),
        "all_replays_refused": (c["signing"] or {}).get("rejected_replay") == replayed}
    all_copied = list(sat_frames(base / "a1_gcs" / "gcs.tlog"))

    # a2: restart as udpin; a udpout station flies it; its frames (and a1's) replayed over UDP
    pu = free_port()
    e = emu(base / "a2_emu.log", f"udpin:{HOST}:{pu}", 40, *sign, "--signing-state", str(state))
    wait_bound(e, pu)
    g = gcs(base / "a2_gcs", f"udpout:{HOST}:{pu}", 8.0, *sign)
    time.sleep(5.0)
    copied = sat_frames(base / "a2_gcs" / "gcs.tlog")
    replayed = send_udp(pu, all_copied + copied)
    wait_exit(g, 30)
    sigint_and_time(e)
    st, sent = exit_stats(base / "a2_emu.log"), len(sat_frames(base / "a2_gcs" / "gcs.tlog"))
    c = core_of(st)
    res["udp_other_port"] = {
        "station_sent": sent, "replayed": replayed, **c,
        "accepted_replays": max(0, (c["commands_accepted"] or 0) - sent),
        "all_replays_refused": (c["signing"] or {}).get("rejected_replay") == replayed}
    all_copied += sat_frames(base / "a2_gcs" / "gcs.tlog")
    t_copied = time.time()

    # a3: restarted emulators, no station: everything copied, replayed (oldest first)
    for name, kind, state_arg in (("restart_udp", "udpin", str(state)), ("restart_tcp", "tcpin", str(state)),
                                  ("control_restart_udp_no_state", "udpin", "none")):
        port = free_port("tcp" if kind == "tcpin" else "udp")
        log = base / f"a3_{name}.log"
        e = emu(log, f"{kind}:{HOST}:{port}", 30, *sign, "--signing-state", state_arg)
        wait_bound(e, port, "tcp" if kind == "tcpin" else "udp")
        if kind == "tcpin":
            replayed = send_tcp(port, all_copied, 1.5) + send_tcp(port, all_copied, 1.5)
        else:
            replayed = send_udp(port, all_copied)
            time.sleep(1.0)
        sigint_and_time(e)
        c = core_of(exit_stats(log))
        res[name] = {"replayed": replayed, "oldest_frame_age_s": frame_age_s(all_copied[0]) if all_copied else None,
                     **c, "accepted_replays": c["commands_accepted"]}
    res["frames_copied_at_unix_s"] = round(t_copied, 1)
    res["scan"] = {"a1_gcs_tlog": scan_tlog(base / "a1_gcs" / "gcs.tlog"),
                   "a2_gcs_tlog": scan_tlog(base / "a2_gcs" / "gcs.tlog")}
    ok = all(res[k]["accepted_replays"] == 0 for k in ("tcp_fresh_connections", "udp_other_port", "restart_udp",
                                                        "restart_tcp"))
    ok = ok and res["tcp_fresh_connections"]["all_replays_refused"] and res["udp_other_port"]["all_replays_refused"]
    res["control_detects_acceptance"] = (res["control_restart_udp_no_state"]["accepted_replays"] or 0) > 0
    res["pass"] = bool(ok)
    return res


# ------------------------------------------------------------------------------ b) spoofed time
def case_spoof(base: Path, ahead_s: float | None) -> dict:
    pg = free_port()
    g = gcs(base, f"udpin:{HOST}:{pg}", 22.0)
    wait_bound(g, pg)
    tap = Tap(pg, 60.0)
    tap.start()
    e = emu(base / "emu.log", f"udpout:{HOST}:{tap.port}", 40)
    time.sleep(5.0)  # TIMESYNC valid, the step flying
    if ahead_s is None:  # the control flight: the same, no spoofer
        time.sleep(14.0)
        sp = {"pairs_sent": 0, "ahead_s": None, "rate_hz": 0.0}
    else:
        sp = spoof(tap, pg, ahead_s, 10.0, 14.0)
    wait_exit(g, 40)
    ints = sigint_and_time(e)
    tap.stop_evt.set()
    tap.join(timeout=2)
    s = summary(base)
    events = [ev.get("text", "") for ev in s["events"]]
    res = {
        **sp, "status": s.get("status"), "final_abs_error_rad": s.get("final_abs_error_rad"),
        "iae_theta_rad_s": s.get("iae_theta_rad_s"), "n_yc_max_abs_g": s.get("n_yc_max_abs_g"),
        "ticks": s["ticks"], "telemetry_samples": s["telemetry_samples"], "stale_samples": s["stale_samples"],
        "rx_future_stamped": s["counters"]["rx_future_stamped"],
        "vehicle_restarted_events": sum("vehicle restarted" in t for t in events),
        "future_events": [t for t in events if "future" in t][:3],
        "peer_changes_refused": s["peer_changes_refused"], "lambda_hat_final": s["lambda_hat_final"],
        "emu_commands_accepted": (exit_stats(base / "emu.log").get("core") or {}).get("commands_accepted"),
        "sigint_s": ints,
        "scan": {"from_vehicle": tap.from_vehicle.result(), "from_station": tap.from_station.result(),
                 "gcs_tlog": scan_tlog(base / "gcs.tlog")},
    }
    res["pass"] = (res["status"] == "settled" and res["vehicle_restarted_events"] == 0
                   and res["rx_future_stamped"] >= sp["pairs_sent"])
    return res


# ------------------------------------------------------------------------------ c) floods
def paced(fn, rate_hz: float, duration_s: float, batch: int) -> int:
    """Call fn() rate_hz times a second in batches for duration_s; returns calls made."""
    n, t0 = 0, time.monotonic()
    total = int(rate_hz * duration_s)
    for _ in range(total // batch + 1):
        now = time.monotonic() - t0
        if n >= total or now >= duration_s + 2.0:
            break
        for _ in range(batch):
            fn()
        n += batch
        ahead = n / rate_hz - (time.monotonic() - t0)
        if ahead > 0:
            time.sleep(ahead)
    return n


def case_param_flood(base: Path) -> dict:
    pg = free_port()
    g = gcs(base, f"udpin:{HOST}:{pg}", 60.0)
    wait_bound(g, pg)
    tap = Tap(pg, 90.0)
    tap.start()
    e = emu(base / "emu.log", f"udpout:{HOST}:{tap.port}", 80)
    pe = emu_ready_port(e)
    rss = RssSampler([e, g], 0.5, 80.0)
    rss.start()
    time.sleep(6.0)
    stranger = mv.MAVLink(None, 77, 190)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    frame = [mv.MAVLink_param_set_message(1, 1, b"FS_TIMEOUT_S", 5.0, mv.MAV_PARAM_TYPE_REAL32)]

    def one():
        buf = frame[0].pack(stranger)
        stranger.seq = (stranger.seq + 1) % 256
        sock.sendto(buf, (HOST, pe))

    rss.phase = "during"
    t0 = time.monotonic()
    sent = paced(one, 1900.0, 30.0, 19)
    flood_s = time.monotonic() - t0
    sock.close()
    rss.phase = "after"
    time.sleep(5.0)
    ints = sigint_and_time(g, e)
    rss.stop_evt.set()
    tap.stop_evt.set()
    tap.join(timeout=2)
    s = summary(base)
    st = exit_stats(base / "emu.log")
    core = st.get("core") or {}
    res = {
        "param_sets_sent": sent, "flood_s": round(flood_s, 1),
        "emu_rx_datagrams": (st.get("io") or {}).get("rx_datagrams"),
        "emu_replies_suppressed": core.get("replies_suppressed"),
        "station_events": len(s["events"]), "events_coalesced": s["events_coalesced"],
        "events_dropped": s["events_dropped"], "summary_json_bytes": (base / "summary.json").stat().st_size,
        "status": s.get("status"), "ticks": s["ticks"], "emu_commands_accepted": core.get("commands_accepted"),
        "rss_mib": rss.table(), "sigint_s": ints,
        "scan": {"from_vehicle": tap.from_vehicle.result(), "from_station": tap.from_station.result(),
                 "gcs_tlog": scan_tlog(base / "gcs.tlog")},
    }
    r = res["rss_mib"]
    growth = {n: round(r[n]["after"]["last"] - r[n]["before"]["last"], 1) for n in r if "after" in r[n]}
    res["rss_growth_mib"] = growth
    res["pass"] = (res["station_events"] <= 1000 and res["summary_json_bytes"] < 1_000_000
                   and all(v < 20 for v in growth.values()) and all(v is not None and v < 5 for v in ints.values()))
    return res


def case_junk_flood(base: Path) -> dict:
    pe, pn = free_port(), free_port()
    limit = "delay 1s limit 20000"
    e = emu(base / "emu.log", f"udpin:{HOST}:{pe}", 200, "--set", "stats.interval_s=1", uplink=limit,
            downlink="delay 250ms")
    wait_bound(e, pe)
    n = start_netem(base / "netem.log", f"udp:{HOST}:{pn}", f"udp:{HOST}:{pe}", limit, "", "--stats-interval", "0",
                    "--duration", "200", cwd=ROOT)
    wait_bound(n, pn)
    g = gcs(base / "gcs", f"udpout:{HOST}:{pn}", 200.0, "--set", "link.uplink_delay_s=2.0")
    rss = RssSampler([n, e, g], 0.5, 120.0)
    rss.start()
    time.sleep(8.0)
    junk = [os.urandom(65_000) for _ in range(8)]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
    res: dict = {}
    overruns = {"before": last_overruns(e.log)}
    for target, port in (("netem", pn), ("emu", pe)):
        k = [0]
        errors = [0]

        def one():
            try:
                sock.sendto(junk[k[0] % 8], (HOST, port))
            except OSError:
                errors[0] += 1
            k[0] += 1

        rss.phase = f"during_{target}"
        t0 = time.monotonic()
        sent = paced(one, 2000.0, 12.0, 20)
        res[f"flood_{target}"] = {"datagrams": sent, "bytes": sent * 65_000, "send_errors": errors[0],
                                  "s": round(time.monotonic() - t0, 1)}
        overruns[f"during_{target}"] = last_overruns(e.log)
        rss.phase = f"after_{target}"
        time.sleep(6.0)
        overruns[f"after_{target}"] = last_overruns(e.log)
    sock.close()
    ints = sigint_and_time(g, n, e)
    rss.stop_evt.set()
    st = exit_stats(base / "emu.log")
    s = summary(base / "gcs")
    res.update({
        "emu_io": st.get("io"), "emu_overruns": st.get("overruns"),
        "emu_overruns_cumulative_at_phase_end": overruns, "emu_max_stats_gap_s": stats_gap(e.log),
        "emu_late_ms_max": (st.get("late_ms") or {}).get("max"),
        "emu_late_ms_p99": (st.get("late_ms") or {}).get("p99"),
        "emu_commands_accepted": (st.get("core") or {}).get("commands_accepted"),
        "emu_links": st.get("links"), "netem_exit": netem_stats(base / "netem.log"),
        "station_ticks": s["ticks"],
        "station_failsafe_events": sum("failsafe" in ev.get("text", "") for ev in s["events"]),
        "rss_mib": rss.table(), "sigint_s": ints, "scan": {"gcs_tlog": scan_tlog(base / "gcs" / "gcs.tlog")},
    })
    r = res["rss_mib"]
    peak = {nm: round(max(v["max"] for v in ph.values()) - ph["before"]["last"], 1) for nm, ph in r.items()}
    res["rss_peak_over_before_mib"] = peak
    res["pass"] = all(v < 100 for v in peak.values()) and all(v is not None and v < 5 for v in ints.values())
    return res


# ------------------------------------------------------------------------------ main
def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "hostile_live"))
    ap.add_argument("--only", default="a,b,c", help="comma list of a,b,c (d is scanned from b and c)")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    only = set(a.only.split(","))
    res: dict = {"host": HOST, "started_unix_s": round(time.time(), 1)}
    t0 = time.monotonic()
    if "a" in only:
        res["a_replay"] = case_replay(out / "a")
        print(json.dumps({"a_replay": res["a_replay"]["pass"]}), flush=True)
    if "b" in only:
        res["b_control_no_spoof"] = case_spoof(out / "b00", None)
        res["b_spoof_0.5s"] = case_spoof(out / "b05", 0.5)
        res["b_spoof_0.9s"] = case_spoof(out / "b09", 0.9)
        print(json.dumps({"b": [res["b_spoof_0.5s"]["pass"], res["b_spoof_0.9s"]["pass"]]}), flush=True)
    if "c" in only:
        res["c_param_set_flood"] = case_param_flood(out / "c1")
        res["c_junk_flood"] = case_junk_flood(out / "c2")
        print(json.dumps({"c": [res["c_param_set_flood"]["pass"], res["c_junk_flood"]["pass"]]}), flush=True)
    scans = {}
    for case, r in res.items():
        if isinstance(r, dict) and "scan" in r:
            for where, sc in r["scan"].items():
                scans[f"{case}/{where}"] = {"frames": sc["frames"], "non_finite": sc["non_finite"]}
    res["d_non_finite_scan"] = {"by_source": scans, "frames": sum(v["frames"] for v in scans.values()),
                                "non_finite": sum(v["non_finite"] for v in scans.values())}
    res["d_non_finite_scan"]["pass"] = res["d_non_finite_scan"]["non_finite"] == 0 and bool(scans)
    res["wall_s"] = round(time.monotonic() - t0, 1)
    text = json.dumps(res, indent=1, default=str)
    (out / "hostile_live.json").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
