"""What rps-ident needs from a ground-station tlog (both directions, as rps-gcs writes it).

A tlog stamps each frame with the *wall* time it was written, which for a received frame is
its arrival: the link's delay is in it. So nothing here uses those stamps for the vehicle's
timing. Commands carry the station's own clock (NAMED_VALUE_FLOAT "NYC" time_boot_ms); load
samples carry the vehicle's (SCALED_IMU time_boot_ms or HIGHRES_IMU time_usec); the TIMESYNC
exchanges in the same log give the offset between the two (lowest round trip wins), and the
wall stamps serve only to place the station's own clock on the wall clock (to time the replies).
"""

from __future__ import annotations

import os
import types
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

G_MPS2 = 9.80665


@dataclass
class TlogSeries:
    t_cmd_s: list = field(default_factory=list)  # station clock
    n_yc_g: list = field(default_factory=list)
    t_thrust_s: list = field(default_factory=list)
    thrust: list = field(default_factory=list)
    t_load_vehicle_s: list = field(default_factory=list)  # vehicle clock
    n_y_g: list = field(default_factory=list)
    load_arrival_wall_s: list = field(default_factory=list)
    airspeed_mps: list = field(default_factory=list)
    airspeed_arrival_wall_s: list = field(default_factory=list)
    requests: list = field(default_factory=list)  # (wall, ts1_s) of the station's TIMESYNC requests
    replies: list = field(default_factory=list)  # (wall, ts1_s, tc1_s) of the vehicle's replies
    vehicle_sysid: int | None = None


@dataclass(frozen=True)
class Timing:
    wall_at_station_zero_s: float
    offset_s: float  # station clock - vehicle clock, at vehicle time 0 (plus drift * t_vehicle)
    rtt_s: float  # lowest round trip
    rtt_median_s: float
    downlink_s: float  # median, from the load samples' own timestamps
    uplink_s: float  # median round trip - downlink
    drift: float = 0.0  # d(offset)/d(vehicle time): PX4 SIH's clock runs slow on a loaded host

    def to_station_s(self, t_vehicle_s):
        """Vehicle timestamps (s, scalar or array) on the station's clock."""
        return t_vehicle_s + self.offset_s + self.drift * t_vehicle_s


def mavutil_v2() -> types.ModuleType:
    """pymavlink's ``mavutil``, its dialect loaded for MAVLink 2 (loaded again if something
    imported it for MAVLink 1 first).

    The rest of rps packs and parses with ``pymavlink.dialects.v20.common``, MAVLink 2 by
    construction, and sets nothing. ``mavutil`` instead picks its wire version from the
    environment (``MAVLINK20`` present: MAVLink 2) whenever it loads a dialect, on its own import
    and in ``set_dialect``. Reading tlogs is rps's one use of it, so this is the one place rps
    sets ``MAVLINK20``."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    if mavutil.mavlink.WIRE_PROTOCOL_VERSION != "2.0":
        mavutil.set_dialect(mavutil.current_dialect)
    return mavutil


def read_tlog(path: str | Path, station_sysid: int = 255) -> TlogSeries:
    mavutil = mavutil_v2()  # at the edge: a file reader
    s = TlogSeries()
    mlog = mavutil.mavlink_connection(str(path), robust_parsing=True)
    load_kind = None
    while True:
        m = mlog.recv_match()
        if m is None:
            break
        kind, src, wall = m.get_type(), m.get_srcSystem(), getattr(m, "_timestamp", None)
        if kind == "BAD_DATA" or wall is None:
            continue
        if src == station_sysid:
            if kind == "NAMED_VALUE_FLOAT" and _name(m.name) == "NYC":
                s.t_cmd_s.append(m.time_boot_ms * 1e-3)
                s.n_yc_g.append(m.value)
            elif kind == "SET_ATTITUDE_TARGET" and not m.type_mask & 0x40:
                s.t_thrust_s.append(m.time_boot_ms * 1e-3)
                s.thrust.append(m.thrust)
            elif kind == "TIMESYNC" and m.tc1 == 0:
                s.requests.append((wall, m.ts1 * 1e-9))
            continue
        if kind == "HEARTBEAT" and s.vehicle_sysid is None and m.type != 6 and m.autopilot != 8:
            s.vehicle_sysid = src
        if src != s.vehicle_sysid:
            continue
        if kind == "TIMESYNC" and m.tc1 != 0:
            s.replies.append((wall, m.ts1 * 1e-9, m.tc1 * 1e-9))
        elif kind in ("SCALED_IMU", "HIGHRES_IMU") and load_kind in (None, kind):
            load_kind = kind
            if kind == "SCALED_IMU":
                t_v, n_y = m.time_boot_ms * 1e-3, -m.zacc / 1000.0
            else:
                t_v, n_y = m.time_usec * 1e-6, -m.zacc / G_MPS2
            s.t_load_vehicle_s.append(t_v)
            s.n_y_g.append(n_y)
            s.load_arrival_wall_s.append(wall)
        elif kind == "VFR_HUD":
            s.airspeed_mps.append(m.airspeed)
            s.airspeed_arrival_wall_s.append(wall)
    return s


def _name(raw) -> str:
    return (raw if isinstance(raw, str) else raw.decode(errors="replace")).rstrip("\x00")


def timing(s: TlogSeries) -> Timing:
    """The clocks and the link, from the log's own TIMESYNC exchanges."""
    if not s.requests or not s.replies:
        raise ValueError("the tlog holds no TIMESYNC exchange: cannot place the vehicle's clock")
    w0 = float(np.median([wall - ts1 for wall, ts1 in s.requests]))
    sent = {round(ts1, 9) for _, ts1 in s.requests}
    samples = []
    for wall, ts1, tc1 in s.replies:
        if round(ts1, 9) not in sent:
            continue  # not one of ours
        arrival = wall - w0
        rtt = arrival - ts1
        if 0.0 <= rtt < 30.0:
            samples.append((rtt, 0.5 * (ts1 + arrival) - tc1, tc1))
    if not samples:
        raise ValueError("no TIMESYNC reply in the tlog matches a request of the station")
    rtt, offset, _ = min(samples)
    offset, drift = _offset_line(samples, offset)
    tm = Timing(w0, offset, rtt, float(np.median([r for r, _, _ in samples])), 0.0, 0.0, drift)
    t_meas = tm.to_station_s(np.asarray(s.t_load_vehicle_s))
    down = float(np.median(np.asarray(s.load_arrival_wall_s) - w0 - t_meas)) if s.t_load_vehicle_s else 0.0
    down = max(down, 0.0)
    return Timing(w0, offset, rtt, tm.rtt_median_s, down, max(tm.rtt_median_s - down, 0.0), drift)


def _offset_line(samples, offset_min_rtt: float, window_s: float = 5.0) -> tuple[float, float]:
    """(offset at vehicle time 0, drift): a line through the lowest-round-trip exchange of each
    ``window_s`` of vehicle time. One offset for a whole run assumes the two clocks tick at the
    same rate; PX4 SIH's did not (0.8 % slow, 0.3 s over an excitation: the fit then smears the
    dead time). Too short a log for a slope: the single lowest-round-trip offset, no drift."""
    best: dict[int, tuple[float, float, float]] = {}
    for rtt, off, tc1 in samples:
        k = int(tc1 // window_s)
        if k not in best or rtt < best[k][0]:
            best[k] = (rtt, off, tc1)
    pts = np.array([(tc1, off) for _, off, tc1 in best.values()])
    if len(pts) < 4 or np.ptp(pts[:, 0]) < 15.0:
        return offset_min_rtt, 0.0
    slope, intercept = np.polyfit(pts[:, 0], pts[:, 1], 1)
    return float(intercept), float(slope)
