"""The lockstep's two links, decided before the run: commands and TIMESYNC requests up,
telemetry and TIMESYNC replies down, through a fixed delay or the netem model.

Each direction is one link object (``FixedDelay``, or ``NetemLink`` from ``[link]
uplink_netem`` / ``downlink_netem``, seeded from ``sim.seed`` with its per-direction streams)
driven with every packet the live processes would put on it, in send order, so the TIMESYNC
exchange consumes the same random streams as the commands and the telemetry. The closed loop
then reads plain arrays (``LinkSchedule``); the TIMESYNC exchange never depends on the flight,
so it is decided here too, reply times and vehicle stamps included.

Packet sizes (for ``rate``) are the MAVLink 2 frames the station and the emulator send
(``FRAME_BYTES``, checked against pymavlink in tests/sim/test_sim_links.py). A telemetry
sample is one packet carrying the four frames streamed at the telemetry rate, and a command
one packet carrying its two frames: one loss and one delay draw per sample or command, as if
each went in one datagram. A corrupted packet is a lost one: the receiver's MAVLink CRC drops
the frame (counted as ``corrupted`` and in ``lost``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rps_vehicle_emu.link.delay import EPS_S, FixedDelay
from rps_vehicle_emu.link.netem import NetemLink
from rps_sim.schedule import LinkSchedule, drive_frames

# MAVLink 2 frame lengths [bytes] (10 header + payload after trailing-zero truncation + 2 CRC),
# unsigned, as packed at flight values: the rps adapter's command (rps_gcs.adapters.rps) and
# the rps emulator's telemetry (rps_vehicle_emu.emu.telemetry, the adapter's WANTED streams).
FRAME_BYTES = {"SET_ATTITUDE_TARGET": 51, "NAMED_VALUE_FLOAT": 23, "LOCAL_POSITION_NED": 40,
               "HIGHRES_IMU": 74, "ATTITUDE": 36, "VFR_HUD": 31, "TIMESYNC": 25}
COMMAND_BYTES = FRAME_BYTES["SET_ATTITUDE_TARGET"] + FRAME_BYTES["NAMED_VALUE_FLOAT"]
TELEMETRY_BYTES = sum(FRAME_BYTES[k] for k in ("LOCAL_POSITION_NED", "HIGHRES_IMU", "ATTITUDE", "VFR_HUD"))
TIMESYNC_BYTES = FRAME_BYTES["TIMESYNC"]
COUNTER_KEYS = ("sent", "delivered", "lost", "corrupted", "dropped_limit", "duplicated", "reordered")


@dataclass(frozen=True)
class TimesyncExchange:
    """The station's TIMESYNC requests and the vehicle's replies as the station gets them.
    ``reply.packet[j]`` indexes ``reply_request`` / ``reply_tc1_s`` (one reply per request
    the vehicle received: a duplicated request is answered twice)."""

    request_t_s: np.ndarray  # float64: send time of request i (its ts1)
    reply: LinkSchedule  # deliveries of replies at the station
    reply_request: np.ndarray  # int64: the request a reply answers
    reply_tc1_s: np.ndarray  # float64: the vehicle clock when it answered


@dataclass(frozen=True)
class LinkPlan:
    uplink: LinkSchedule  # commands: packet = control tick index
    downlink: LinkSchedule  # telemetry: packet = sample index
    timesync: TimesyncExchange
    counters: dict  # {"uplink": {...}, "downlink": {...}}: COUNTER_KEYS, TIMESYNC included


def build_direction(link_cfg, seed: int, direction: str):
    """The true link of one direction: the netem spec when given, else the fixed delay."""
    spec = getattr(link_cfg, f"{direction}_netem")
    if spec is not None:
        return NetemLink(spec, seed=seed, direction=direction)
    return FixedDelay(getattr(link_cfg, f"{direction}_delay_s"))


def _merge(a_steps: np.ndarray, b_steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sends of two kinds in one send order (a before b at the same step): (steps, kind 0/1)."""
    steps = np.concatenate([a_steps, b_steps])
    kind = np.concatenate([np.zeros(len(a_steps), np.int64), np.ones(len(b_steps), np.int64)])
    order = np.lexsort((kind, steps))
    return steps[order], kind[order]


def _split(sch: LinkSchedule, kind: np.ndarray, index_of: np.ndarray, want: int) -> LinkSchedule:
    mask = kind[sch.packet] == want
    return LinkSchedule(sch.deliver_t_s[mask], index_of[sch.packet[mask]])


def _within_kind_index(kind: np.ndarray) -> np.ndarray:
    out = np.empty(len(kind), np.int64)
    for k in (0, 1):
        m = kind == k
        out[m] = np.arange(int(m.sum()))
    return out


def _counters(link, sch: LinkSchedule, corrupted: int) -> dict:
    late = 0
    newest = -1
    for p in sch.packet.tolist():  # arrivals after a later-sent packet (jitter or reorder)
        late += p < newest
        newest = max(newest, p)
    own = link.counters() if isinstance(link, NetemLink) else {}
    return {"sent": link.sent, "delivered": len(sch),
            "lost": own.get("lost", 0) + corrupted + own.get("dropped_limit", 0),
            "corrupted": corrupted, "dropped_limit": own.get("dropped_limit", 0),
            "duplicated": own.get("duplicated", 0), "reordered": late}


def _drive(link, steps: np.ndarray, kind: np.ndarray, sizes: tuple[int, int], dt_s: float):
    send_t = np.array([int(k) * dt_s for k in steps.tolist()])
    size = np.where(kind == 0, sizes[0], sizes[1])
    return drive_frames(link, send_t, size)


def link_plan(cfg, dt_s: float) -> LinkPlan:
    """Both directions of a whole run, sent at plant steps k (t = k * dt): one command per
    control tick and a TIMESYNC request every ``1 / timesync_hz`` up; one sample every
    telemetry period and a reply at the first plant step at or after each request's arrival down."""
    f = cfg.file
    n_steps = round(f.sim.duration_s * f.sim.plant_rate_hz)
    spt = round(f.sim.plant_rate_hz / f.station.control_rate_hz)
    sync_every = spt * round(f.station.control_rate_hz / f.link.timesync_hz)
    up_link = build_direction(f.link, f.sim.seed, "uplink")
    down_link = build_direction(f.link, f.sim.seed, "downlink")
    up_steps, up_kind = _merge(np.arange(0, n_steps + 1, spt), np.arange(0, n_steps + 1, sync_every))
    up_sch, up_corrupt = _drive(up_link, up_steps, up_kind, (COMMAND_BYTES, TIMESYNC_BYTES), dt_s)
    up_index = _within_kind_index(up_kind)
    requests = _split(up_sch, up_kind, up_index, 1)
    request_t = np.arange(0, n_steps + 1, sync_every) * dt_s
    # the vehicle answers on the plant step that hands it the request
    reply_steps = np.array([math.ceil((t - EPS_S) / dt_s) for t in requests.deliver_t_s.tolist()], np.int64)
    down_steps, down_kind = _merge(np.arange(0, n_steps + 1, f.sim.plant_rate_hz // f.sim.telemetry_rate_hz),
                                   reply_steps)  # in request delivery order, so non-decreasing
    down_sch, down_corrupt = _drive(down_link, down_steps, down_kind, (TELEMETRY_BYTES, TIMESYNC_BYTES), dt_s)
    down_index = _within_kind_index(down_kind)
    exchange = TimesyncExchange(request_t, _split(down_sch, down_kind, down_index, 1), requests.packet,
                                reply_steps * dt_s)
    counters = {"uplink": _counters(up_link, up_sch, up_corrupt),
                "downlink": _counters(down_link, down_sch, down_corrupt)}
    return LinkPlan(_split(up_sch, up_kind, up_index, 0), _split(down_sch, down_kind, down_index, 0),
                    exchange, counters)
