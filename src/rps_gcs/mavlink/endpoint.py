"""The ground station's MAVLink endpoint, sans-I/O: datagrams in, events out; commands to frames.

One receive path dispatches every message by type (pymavlink's ``recv_match(type=...)``
would throw the others away). Malformed input is counted and dropped, never raised. The
station follows exactly one target system: the configured sysid, or (target_system = 0) the
first autopilot that streams telemetry, for the whole run. Until one does, it talks to the first
autopilot heard, provisionally (so that its telemetry request reaches it), replaced by the one
autopilot still on the link if it falls silent: a stranger's heartbeats sent before the vehicle
starts do not capture the station. Every autopilot heard is remembered (``others_heard``) and
the process says so. Traffic from other systems is counted and ignored.

Telemetry mapping (docs/protocol.md): flight-path angle gamma = atan2(-vz, |v_horizontal|)
from LOCAL_POSITION_NED (m/s; GLOBAL_POSITION_INT cm/s as fallback); normal load
n_y = -zacc / g from HIGHRES_IMU (m/s^2; SCALED_IMU mG as fallback) — the body-axis specific
force, as on real hardware (RAW_IMU, which ArduPilot fills in mG, as the last fallback);
airspeed from VFR_HUD or |v|; for the display only, altitude (VFR_HUD.alt, m), heading
(ATTITUDE.yaw) and the local position (LOCAL_POSITION_NED x, y, z, m). It keeps none of them:
they come out as events (``Attitude``, ``AirData``, ``Position``, ``VehicleHeartbeat``) that
``rps_gcs.mavlink.vehicle`` folds into the vehicle's state. What to send is the autopilot
adapter's business (rps_gcs.adapters); this object only decodes, encodes, signs and counts.

With a signing key every frame sent is signed and every frame received must carry a valid,
fresh signature; rejected frames are counted by reason in ``signing_counters``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.mavlink import signing
from rps_gcs.mavlink.finite import finite as _finite, has_non_finite_field
from rps_gcs.mavlink.timesync import SyncSample, TimesyncEstimator

G_MPS2 = 9.80665

# telemetry the station asks for with MAV_CMD_SET_MESSAGE_INTERVAL
WANTED = (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mavlink.MAVLINK_MSG_ID_HIGHRES_IMU,
          mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_VFR_HUD)
# a sample whose vehicle stamp maps (by the TIMESYNC offset) later than now + this margin is
# refused: a real sample is never measured after it arrived. The offset's own error (half the
# link asymmetry) is covered because a real sample's estimated age is about RTT/2 whatever the
# asymmetry; the margin is for jitter of the offset's sample, clock drift and ms stamps.
FUTURE_MARGIN_S = 0.1
# an autopilot not heard for this long is gone (HEARTBEAT is 1 Hz): it no longer blocks a choice
AUTOPILOT_TTL_S = 3.0
TELEMETRY = frozenset({"ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "HIGHRES_IMU", "SCALED_IMU",
                       "RAW_IMU", "VFR_HUD"})  # what shows the followed system is a vehicle that streams


@dataclass(frozen=True)
class VehicleHeartbeat:
    t_s: float
    sysid: int
    autopilot: int
    custom_mode: int
    base_mode: int
    system_status: int = 0


@dataclass(frozen=True)
class Attitude:
    pitch_rad: float
    roll_rad: float
    yaw_rad: float | None  # None: not finite (the last good heading stays)


@dataclass(frozen=True)
class AirData:
    airspeed_mps: float | None  # None below 1 m/s (no airspeed sensor, or not flying)
    altitude_m: float | None  # None: not finite (the last good altitude stays)


@dataclass(frozen=True)
class Position:
    ned_m: tuple[float, float, float]  # LOCAL_POSITION_NED x, y, z


@dataclass(frozen=True)
class Retargeted:
    """A provisional target replaced by the one that streams: everything measured of the old
    one is gone (its clock offset here; the session's samples in the intake)."""

    was: int
    now: int


@dataclass(frozen=True)
class Kinematics:
    t_vehicle_s: float
    gamma_rad: float
    speed_mps: float


@dataclass(frozen=True)
class Load:
    t_vehicle_s: float
    n_y_g: float


@dataclass(frozen=True)
class StatusText:
    t_s: float
    severity: int
    text: str


@dataclass(frozen=True)
class CommandAck:
    t_s: float
    command: int
    result: int


@dataclass(frozen=True)
class ParamValue:
    t_s: float
    name: str
    value: float


@dataclass(frozen=True)
class Synced:
    sample: SyncSample


@dataclass
class EndpointCounters:
    rx_bytes: int = 0
    rx_frames: int = 0
    rx_bad: int = 0
    rx_other_system: int = 0
    tx_frames: int = 0
    rx_rejected_signing: int = 0  # frames refused by the signing check (details: signing_counters)
    rx_non_finite: int = 0  # telemetry frames (or fields) dropped: NaN, inf, or a value that overflows
    rx_future_stamped: int = 0  # samples stamped later than now + FUTURE_MARGIN_S (TIMESYNC valid)
    tx_non_finite: int = 0  # our own messages not sent: a non-finite field (a bug upstream, never the wire)
    tx_dropped: int = 0  # frames not handed to a stream peer that stopped reading (its buffer is full)
    by_type: dict[str, int] = field(default_factory=dict)


class _Capture:
    def __init__(self):
        self.frames: list[bytes] = []

    def write(self, buf: bytes) -> None:
        self.frames.append(bytes(buf))


class GcsEndpoint:
    def __init__(self, sysid: int = 255, compid: int = 190, target_system: int | None = None,
                 signing_key: bytes | None = None, unix_at_zero_s: float = 0.0):
        self._cap = _Capture()
        self.tx = mavlink.MAVLink(self._cap, srcSystem=sysid, srcComponent=compid)
        self.rx = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.rx.robust_parsing = True
        self.target_system, self.target_component = target_system, 1
        self.autopilots: dict[int, tuple[float, int]] = {}  # sysid -> last HEARTBEAT's time, component
        self.target_locked = target_system is not None  # a configured target never changes
        self._retargeted: list[Retargeted] = []  # said in the next receive()'s events, in order
        self.sync = TimesyncEstimator()
        self.counters = EndpointCounters()
        self._rx_raw: list[bytes] = []  # every received frame's bytes, for the tlog (take_received)
        self.from_target = False  # the last receive() held a valid frame from the target system
        self.signing_key = signing_key
        self.unix_at_zero_s = unix_at_zero_s  # wall clock at now_s = 0, for signing timestamps
        self.signing_counters = signing.SigningCounters()
        # the message each sample is built from, when the adapter says (None: by preference order)
        self.kinematics_source: str | None = None
        self.load_source: str | None = None
        if signing_key is not None:
            signing.enable(self.tx, signing_key, unix_at_zero_s, sign_outgoing=True)
            signing.enable(self.rx, signing_key, unix_at_zero_s, sign_outgoing=False)

    # ---- receive ----------------------------------------------------------------------
    def receive(self, now_s: float, data: bytes, stream: bool = False) -> list:
        """Parse one UDP datagram (``stream=False``: it stands alone, so a partial frame left
        by an earlier datagram is discarded, counted as bad, and cannot swallow this one) or
        the next chunk of a byte stream (TCP, serial: frames may span chunks)."""
        self.counters.rx_bytes += len(data)
        self.from_target = False
        if not stream and len(self.rx.buf) - self.rx.buf_index > 0:
            self.counters.rx_bad += 1
            self.rx.buf, self.rx.buf_index = bytearray(), 0
        try:
            msgs = self.rx.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some malformed input despite robust_parsing
            self.counters.rx_bad += 1
            self.rx.buf, self.rx.buf_index = bytearray(), 0
            return []
        events = []
        for m in msgs:
            try:
                ev = self._dispatch(now_s, m)
            except Exception:  # a frame with a valid CRC but nonsense content
                self.counters.rx_bad += 1
                ev = None
            events += self._retargeted  # before the frame's own events: they are the new target's
            self._retargeted = []
            events += ev if isinstance(ev, tuple) else () if ev is None else (ev,)
        return events

    def take_received(self) -> list[bytes]:
        """The bytes of every valid frame received since the last call (the tlog's)."""
        raw, self._rx_raw = self._rx_raw, []
        return raw

    def sample_sources(self, kinematics: str | None, load: str | None) -> None:
        """The messages samples are built from (the adapter's choice; None: by preference order)."""
        self.kinematics_source, self.load_source = kinematics, load

    def restart_clock(self) -> None:
        """The vehicle's clock is new (it restarted): its TIMESYNC offset is measured afresh."""
        self.sync = TimesyncEstimator()

    def _dispatch(self, now_s: float, m):
        kind = m.get_type()
        if kind == "BAD_DATA":
            if self.signing_key is not None and signing.is_signature_rejection(m):
                self.counters.rx_rejected_signing += 1
                signing.count_rejection(self.signing_counters, bytes(m.data), self.signing_key)
            else:
                self.counters.rx_bad += 1
            return None
        if self.signing_key is not None and m.get_signed():
            self.signing_counters.accepted_signed += 1
        self.counters.rx_frames += 1
        # ids this dialect does not know come out as UNKNOWN_<id>: one key for all of them, so
        # garbage cannot grow the table without bound
        key = "UNKNOWN" if kind.startswith("UNKNOWN") else kind
        self.counters.by_type[key] = self.counters.by_type.get(key, 0) + 1
        self._rx_raw.append(bytes(m.get_msgbuf()))
        src = m.get_srcSystem()
        if kind == "HEARTBEAT":
            if m.type == mavlink.MAV_TYPE_GCS or m.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                return None
            self.autopilots[src] = (now_s, m.get_srcComponent())
            if not self.target_locked:  # target_system = 0: the first autopilot heard, provisionally
                self._retarget(choose_target(self.autopilots, self.target_system, now_s))
        if kind in TELEMETRY and not self.target_locked and src in self.autopilots:
            self._retarget(src)  # the first autopilot that streams is the vehicle, for the whole run
            self.target_locked = True
        if src != self.target_system:
            self.counters.rx_other_system += 1
            return None
        self.from_target = True
        handler = getattr(self, "_on_" + kind.lower(), None)
        return handler(now_s, m) if handler else None

    def _retarget(self, new: int | None) -> None:
        was = self.target_system
        if new is not None and new != was:
            self.target_system, self.target_component = new, self.autopilots[new][1]
            if was is not None:
                self._retargeted.append(Retargeted(was, new))
                self.sync = TimesyncEstimator()

    def others_heard(self, now_s: float) -> list[int]:
        """The autopilots other than the followed one heard within ``AUTOPILOT_TTL_S``."""
        return [a for a in live_autopilots(self.autopilots, now_s) if a != self.target_system]

    def _on_heartbeat(self, now_s, m):
        return VehicleHeartbeat(now_s, m.get_srcSystem(), m.autopilot, m.custom_mode, m.base_mode, m.system_status)

    def _skip(self, kind: str, source: str | None, preferred: tuple[str, ...]) -> bool:
        if source is not None:
            return kind != source
        return any(self.counters.by_type.get(p) for p in preferred)

    def _on_local_position_ned(self, now_s, m):
        position = Position((m.x, m.y, m.z)) if _finite(m.x, m.y, m.z) else None  # the track, always
        kin = (None if self._skip("LOCAL_POSITION_NED", self.kinematics_source, ())
               else self._kinematics(now_s, m.time_boot_ms * 1e-3, m.vx, m.vy, m.vz))
        return tuple(e for e in (position, kin) if e is not None)

    def _on_global_position_int(self, now_s, m):
        if self._skip("GLOBAL_POSITION_INT", self.kinematics_source, ("LOCAL_POSITION_NED",)):
            return None  # the float message is preferred when both come
        return self._kinematics(now_s, m.time_boot_ms * 1e-3, m.vx * 0.01, m.vy * 0.01, m.vz * 0.01)

    def _kinematics(self, now_s: float, t_vehicle_s: float, vx: float, vy: float, vz: float) -> Kinematics | None:
        vh = math.hypot(vx, vy)
        speed = math.hypot(vh, vz)
        if not _finite(vx, vy, vz, speed):  # one NaN would poison the predictor for good
            self.counters.rx_non_finite += 1
            return None
        if self._from_the_future(now_s, t_vehicle_s):
            return None
        return Kinematics(t_vehicle_s, math.atan2(-vz, vh), speed)

    def _load(self, now_s: float, t_vehicle_s: float, zacc: float, per_g: float) -> Load | None:
        n_y = -zacc / per_g
        if not _finite(n_y):
            self.counters.rx_non_finite += 1
            return None
        if self._from_the_future(now_s, t_vehicle_s):
            return None
        return Load(t_vehicle_s, n_y)

    def _from_the_future(self, now_s: float, t_vehicle_s: float) -> bool:
        """A sample stamped after it arrived (by the TIMESYNC offset, once there is one): a
        spoofer's, which would otherwise be 'newest' and make the real ones look stale."""
        best = self.sync.best(now_s)
        if best is None or t_vehicle_s + best.offset_s <= now_s + FUTURE_MARGIN_S:
            return False
        self.counters.rx_future_stamped += 1
        return True

    def _on_highres_imu(self, now_s, m):
        if self._skip("HIGHRES_IMU", self.load_source, ()):
            return None
        return self._load(now_s, m.time_usec * 1e-6, m.zacc, G_MPS2)

    def _on_scaled_imu(self, now_s, m):
        if self._skip("SCALED_IMU", self.load_source, ("HIGHRES_IMU",)):
            return None
        return self._load(now_s, m.time_boot_ms * 1e-3, m.zacc, 1000.0)

    def _on_raw_imu(self, now_s, m):
        # "raw" by the spec, but ArduPilot fills it in mG from IMU0 (GCS_Common.cpp send_raw_imu)
        if self._skip("RAW_IMU", self.load_source, ("HIGHRES_IMU", "SCALED_IMU")):
            return None
        return self._load(now_s, m.time_usec * 1e-6, m.zacc, 1000.0)

    def _on_attitude(self, now_s, m):
        if not _finite(m.pitch, m.roll):  # keep the last good attitude
            self.counters.rx_non_finite += 1
            return None
        return Attitude(m.pitch, m.roll, m.yaw if _finite(m.yaw) else None)

    def _on_vfr_hud(self, now_s, m):
        if not _finite(m.airspeed):
            self.counters.rx_non_finite += 1
            return None
        return AirData(m.airspeed if m.airspeed > 1.0 else None, m.alt if _finite(m.alt) else None)

    def _on_timesync(self, now_s, m):
        if m.tc1 == 0:  # the vehicle asks (ArduPilot does): answer with our time
            self.send(now_s, self.tx.timesync_encode(int(now_s * 1e9), m.ts1))
            return None
        s = self.sync.on_reply(now_s, m.ts1, m.tc1)
        return Synced(s) if s is not None else None

    def _on_statustext(self, now_s, m):
        text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
        return StatusText(now_s, m.severity, text.rstrip("\x00"))

    def _on_command_ack(self, now_s, m):
        return CommandAck(now_s, m.command, m.result)

    def _on_param_value(self, now_s, m):
        name = m.param_id if isinstance(m.param_id, str) else m.param_id.decode(errors="replace")
        if not _finite(m.param_value):
            self.counters.rx_non_finite += 1
            return None
        return ParamValue(now_s, name.rstrip("\x00"), float(m.param_value))

    # ---- send -------------------------------------------------------------------------
    def send(self, now_s: float, msg) -> None:
        """Encode (and sign) one message; collected until ``take_frames``. A message with a
        non-finite float is counted (``tx_non_finite``) and not sent: the last guard before
        the wire, whatever an adapter computed."""
        if has_non_finite_field(msg):
            self.counters.tx_non_finite += 1
            return
        if self.signing_key is not None:
            signing.refresh(self.tx, self.unix_at_zero_s + now_s)
        self.tx.send(msg)

    def take_frames(self) -> list[bytes]:
        frames, self._cap.frames = self._cap.frames, []
        self.counters.tx_frames += len(frames)
        return frames

    def heartbeat(self, now_s: float = 0.0) -> None:
        self.send(now_s, self.tx.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                                  mavlink.MAV_STATE_ACTIVE))

    def timesync_request(self, now_s: float) -> None:
        ts1 = int(now_s * 1e9)
        self.sync.on_request(ts1)
        self.send(now_s, self.tx.timesync_encode(0, ts1))  # common.xml's TIMESYNC has no target ids

    def request_params(self, names, now_s: float = 0.0) -> None:
        """PARAM_REQUEST_READ by name (index -1) for each of ``names``."""
        if self.target_system is None:
            return
        for name in names:
            self.send(now_s, self.tx.param_request_read_encode(self.target_system, self.target_component,
                                                               name.encode(), -1))

    def request_intervals(self, rate_hz: float, msg_ids=WANTED, now_s: float = 0.0) -> None:
        if self.target_system is None:
            return
        for msg_id in msg_ids:
            self.send(now_s, self.tx.command_long_encode(self.target_system, self.target_component,
                                                         mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id,
                                                         1e6 / rate_hz, 0, 0, 0, 0, 0))


def live_autopilots(autopilots: dict[int, tuple[float, int]], now_s: float) -> list[int]:
    """The sysids whose last HEARTBEAT (``autopilots[sysid] = (time, component)``) is recent."""
    return sorted(a for a, (t, _) in autopilots.items() if now_s - t <= AUTOPILOT_TTL_S)


def choose_target(autopilots: dict[int, tuple[float, int]], target: int | None, now_s: float) -> int | None:
    """The system to follow while none streams yet: the current one while it is heard, else the
    only autopilot on the link (None while there is none, or more than one)."""
    live = live_autopilots(autopilots, now_s)
    if target is not None and target in live:
        return target
    return live[0] if len(live) == 1 else target


class Assembler:
    """Pairs a Kinematics and a Load measured at the same vehicle instant into one sample.

    Emits (t_vehicle_s, gamma, n_y, speed) when two halves with timestamps within ``tol_s``
    have both arrived, in whatever order the link delivered them (jitter reorders). Halves
    that never find a partner are dropped once ``keep`` newer ones are pending."""

    def __init__(self, tol_s: float = 0.003, keep: int = 64):
        self.tol_s = tol_s
        self.keep = keep
        self._kin: dict[float, Kinematics] = {}
        self._load: dict[float, Load] = {}
        self.paired = 0

    def add(self, ev) -> tuple[float, float, float, float] | None:
        if isinstance(ev, Kinematics):
            mine, other = self._kin, self._load
        elif isinstance(ev, Load):
            mine, other = self._load, self._kin
        else:
            return None
        t = ev.t_vehicle_s
        match = next((t2 for t2 in other if abs(t2 - t) <= self.tol_s), None)
        if match is None:
            mine[t] = ev
            if len(mine) > self.keep:
                del mine[min(mine)]
            return None
        partner = other.pop(match)
        k, ld = (ev, partner) if isinstance(ev, Kinematics) else (partner, ev)
        self.paired += 1
        return k.t_vehicle_s, k.gamma_rad, ld.n_y_g, k.speed_mps
