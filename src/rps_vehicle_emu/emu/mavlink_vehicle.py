"""The emulated autopilot as a pure sans-I/O core: MAVLink bytes in, MAVLink frames out.

``MavlinkVehicle`` owns the vehicle core and a pymavlink dialect object. The shell feeds it
``receive(now_s, datagram)`` (or ``receive_stream`` for TCP) and asks ``poll(now_s)`` for the
frames to send; ``now_s`` is seconds since boot on the emulator's clock and must not go
backwards. The vehicle is stepped at its fixed plant rate up to ``now_s`` (integer step
count, so no drift), telemetry is stamped with the vehicle clock. Nothing in here raises on
peer input: malformed bytes and unwanted messages are counted (``counters``) and dropped.

Message set, units, sign conventions, custom_mode and the failsafe: docs/protocol.md.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.mavlink import signing
from rps_gcs.mavlink.carrier import NYC_NAME, pitch_rate_to_n_yc
from rps_gcs.mavlink.finite import has_non_finite_field
from rps_vehicle_emu.config import CommandLimits
from rps_vehicle_emu.emu.config import EmuFile
from rps_vehicle_emu.vehicle.atmosphere import R_AIR_JPKGK, density_kgpm3
from rps_vehicle_emu.vehicle.model import GAMMA, H, V, coefficients, scaled_aero
from rps_vehicle_emu.vehicle.params import G_MPS2
from rps_vehicle_emu.vehicle.vehicle import Vehicle, VehicleSample

EARTH_RADIUS_M = 6_371_000.0
EPS_S = 1e-9
# telemetry interval requests (MAV_CMD_SET_MESSAGE_INTERVAL, SR_*_HZ): one stream at most
# every plant step and at least every MAX_INTERVAL_S (use -1 / 0 Hz to turn one off); all
# streams together at most STREAM_BUDGET_HZ frames/s, so one request cannot flood the downlink
MAX_INTERVAL_S = 10.0
STREAM_BUDGET_HZ = 1000.0
# replies an unasked-for input can trigger: refusal STATUSTEXTs and full parameter lists
REFUSAL_TEXTS_PER_S, REFUSAL_TEXTS_BURST = 1.0, 5
PARAM_LISTS_PER_S, PARAM_LISTS_BURST = 0.5, 2


class _Budget:
    """A token bucket on the vehicle clock: ``allow(now_s)`` at most ``rate`` per second on
    average, ``burst`` at once."""

    def __init__(self, rate_per_s: float, burst: int):
        self.rate, self.burst = rate_per_s, float(burst)
        self.tokens, self.t_s = float(burst), 0.0

    def allow(self, now_s: float) -> bool:
        self.tokens = min(self.burst, self.tokens + max(now_s - self.t_s, 0.0) * self.rate)
        self.t_s = max(self.t_s, now_s)
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True


class Mode(enum.IntEnum):
    """HEARTBEAT.custom_mode. HOLD and FAILSAFE fly the same law (CAS holds n_yc = 1 g)."""

    HOLD = 0  # boot: no command received yet
    REMOTE = 1  # following the ground station's n_yc (SET_ATTITUDE_TARGET body pitch rate)
    FAILSAFE = 2  # commands stopped for longer than the failsafe timeout


class FsEvent(enum.Enum):
    COMMAND = "valid command"
    TIMEOUT = "command timeout"


# The failsafe state machine, in one place: {state: {event: next_state}}; pairs not listed
# leave the state unchanged.
FAILSAFE_TRANSITIONS: dict[Mode, dict[FsEvent, Mode]] = {
    Mode.HOLD: {FsEvent.COMMAND: Mode.REMOTE},
    Mode.REMOTE: {FsEvent.COMMAND: Mode.REMOTE, FsEvent.TIMEOUT: Mode.FAILSAFE},
    Mode.FAILSAFE: {FsEvent.COMMAND: Mode.REMOTE},
}

SYSTEM_STATUS = {Mode.HOLD: mavlink.MAV_STATE_STANDBY, Mode.REMOTE: mavlink.MAV_STATE_ACTIVE,
                 Mode.FAILSAFE: mavlink.MAV_STATE_CRITICAL}
BASE_MODE = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
             | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mavlink.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
           | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION)
CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
# HIGHRES_IMU.fields_updated: acc (0-2), gyro (3-5), abs pressure (9), diff pressure (10),
# pressure alt (11), temperature (12). No magnetometer.
HIGHRES_FIELDS = 0b1_1110_0011_1111

# Streams: message id -> (rates-section field, parameter name). Parameter names <= 16 chars.
STREAMS: dict[int, tuple[str, str]] = {
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: ("heartbeat_hz", "SR_HEARTBEAT_HZ"),
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: ("sys_status_hz", "SR_SYS_STATUS_HZ"),
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: ("system_time_hz", "SR_SYS_TIME_HZ"),
    mavlink.MAVLINK_MSG_ID_ATTITUDE: ("attitude_hz", "SR_ATTITUDE_HZ"),
    mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: ("attitude_quaternion_hz", "SR_ATT_QUAT_HZ"),
    mavlink.MAVLINK_MSG_ID_HIGHRES_IMU: ("highres_imu_hz", "SR_HRES_IMU_HZ"),
    mavlink.MAVLINK_MSG_ID_SCALED_IMU: ("scaled_imu_hz", "SR_SCALED_IMU_HZ"),
    mavlink.MAVLINK_MSG_ID_RAW_IMU: ("raw_imu_hz", "SR_RAW_IMU_HZ"),
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: ("global_position_int_hz", "SR_GLOBAL_POS_HZ"),
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: ("local_position_ned_hz", "SR_LOCAL_POS_HZ"),
    mavlink.MAVLINK_MSG_ID_VFR_HUD: ("vfr_hud_hz", "SR_VFR_HUD_HZ"),
}


@dataclass
class Counters:
    """What happened to the input, for tests and the periodic stats line."""

    rx_bytes: int = 0
    rx_frames: int = 0  # frames that decoded (any message type)
    rx_bad: int = 0  # undecodable pieces: bad prefix, bad CRC, truncated frame at a datagram end
    rx_bad_datagrams: int = 0  # datagrams / stream chunks with at least one bad piece
    rx_unknown: int = 0  # decoded but not handled here (unknown id or a message we do not use)
    rx_not_for_us: int = 0  # addressed to another system or component
    tx_frames: int = 0
    tx_non_finite: int = 0  # messages not sent: a NaN/inf field (a diverged plant), never on the wire
    commands_accepted: int = 0
    commands_clamped: int = 0  # accepted, n_yc clamped to the structural limits
    commands_rejected: dict[str, int] = field(default_factory=dict)  # by reason
    failsafe_entries: int = 0
    failsafe_exits: int = 0
    params_set: int = 0
    params_refused: int = 0
    replies_suppressed: int = 0  # refusal STATUSTEXTs and parameter lists over their budget
    nyc_logged: int = 0  # NAMED_VALUE_FLOAT "NYC" seen (logging only, never flown)
    signing: dict = field(default_factory=dict)  # with a key: accepted_signed, rejected_* by reason

    def reject(self, reason: str) -> None:
        self.commands_rejected[reason] = self.commands_rejected.get(reason, 0) + 1

    def as_dict(self) -> dict:
        d = dict(vars(self))
        d["commands_rejected"] = dict(self.commands_rejected)
        d["signing"] = dict(self.signing)
        return d


@dataclass(frozen=True)
class Param:
    name: str
    minimum: float
    maximum: float
    integer: bool = False
    read_only: bool = False
    # who commands the vehicle (GCS_SYSID): on an unsigned link one spoofed PARAM_SET would
    # hand the vehicle to anyone, so only a signed frame may change it
    signed_only: bool = False
    # changes the vehicle's safety behaviour: a change is announced (STATUSTEXT) to the GCS
    announce: bool = False

    def __post_init__(self):
        if len(self.name) > 16:
            raise ValueError(f"name: parameter ids are at most 16 characters, got {self.name!r}")

    def check(self, value: float) -> str | None:
        """Why ``value`` cannot be set, or None."""
        if self.read_only:
            return "read-only"
        if not math.isfinite(value) or not self.minimum <= value <= self.maximum:
            return f"must lie in [{self.minimum:g}, {self.maximum:g}]"
        if self.integer and value != round(value):
            return "must be an integer"
        return None


class _Capture:
    """The dialect object's 'file': collects packed frames instead of writing them anywhere."""

    def __init__(self):
        self.frames: list[bytes] = []

    def write(self, buf: bytes) -> None:
        self.frames.append(bytes(buf))


def _int(x: float, lo: int, hi: int) -> int:
    """Round to a wire integer, clipped to its field's range; NaN becomes 0 (never raise)."""
    if x != x:
        return 0
    return lo if x <= lo else hi if x >= hi else int(round(x))


INT16 = (-32768, 32767)
INT32 = (-(2**31), 2**31 - 1)


class MavlinkVehicle:
    """The vehicle as a MAVLink autopilot. Public: ``receive``, ``receive_stream``, ``poll``,
    ``counters``, ``mode``, ``vehicle``, ``interval_s(msg_id)``, ``params``."""

    GCS_SYSID_PARAM = "GCS_SYSID"

    def __init__(self, vehicle: Vehicle, cfg: EmuFile, limits: CommandLimits, boot_unix_s: float = 0.0,
                 signing_key: bytes | None = None):
        self.vehicle = vehicle
        self.cfg = cfg
        self.limits = limits
        self.sysid, self.compid = cfg.mavlink.sysid, cfg.mavlink.compid
        self.boot_unix_s = boot_unix_s
        self.counters = Counters()
        self.mode = Mode.HOLD
        self.last_command_s: float | None = None
        self.last_nyc_logged: float | None = None
        self.load_permille = 0  # set by the shell (CPU load) for SYS_STATUS
        self._out = _Capture()
        self._tx = mavlink.MAVLink(self._out, self.sysid, self.compid)
        self.signing_key = signing_key
        self.signing_counters = signing.SigningCounters()
        if signing_key is not None:
            signing.enable(self._tx, signing_key, boot_unix_s, sign_outgoing=True)
            self.counters.signing = self.signing_counters.as_dict()
        self._parsers: dict[str, mavlink.MAVLink] = {}
        self._signing_streams: dict[tuple[int, int, int], int] = {}  # (link_id, sysid, compid) -> last
        self._aero = scaled_aero(vehicle.params.aero, vehicle.uncertainty)
        self._h0_m = vehicle.x[H]
        self._north_m = 0.0
        self._sample: VehicleSample | None = None
        self._sample_step = -1
        self._rate_hz = 1.0 / vehicle.dt_s
        self._params = self._param_table()
        self.params: dict[str, float] = {p.name: 0.0 for p in self._params}
        self._init_param_values()
        self._refusal_texts = _Budget(REFUSAL_TEXTS_PER_S, REFUSAL_TEXTS_BURST)
        self._param_lists = _Budget(PARAM_LISTS_PER_S, PARAM_LISTS_BURST)
        self._interval_s: dict[int, float | None] = {}
        self._next_due_s: dict[int, float] = {}
        for msg_id in STREAMS:
            self._set_interval(msg_id, self._default_interval_s(msg_id))
        self._handlers: dict[str, Callable] = {
            "SET_ATTITUDE_TARGET": self._on_set_attitude_target,
            "NAMED_VALUE_FLOAT": self._on_named_value_float,
            "TIMESYNC": self._on_timesync,
            "COMMAND_LONG": self._on_command,
            "COMMAND_INT": self._on_command,
            "PARAM_REQUEST_LIST": self._on_param_request_list,
            "PARAM_REQUEST_READ": self._on_param_request_read,
            "PARAM_SET": self._on_param_set,
            "HEARTBEAT": lambda now_s, m: None,  # peers' heartbeats: nothing to do
        }

    # ---------------------------------------------------------------- clock and plant

    @property
    def t_s(self) -> float:
        return self.vehicle.t_s

    def _advance_to(self, now_s: float) -> None:
        """Step the plant to ``now_s``, one step at a time, firing the failsafe on the step
        where the command timeout expires."""
        v = self.vehicle
        target = math.floor(now_s * self._rate_hz + EPS_S)
        dt = v.dt_s
        while v.steps < target:
            v.advance(1)
            x = v.x
            self._north_m += x[V] * math.cos(x[GAMMA]) * dt
            self._after_step()

    def _after_step(self) -> None:
        """Once per plant step (the personality's own laws live here)."""
        if self.mode is Mode.REMOTE and self.vehicle.t_s + EPS_S >= self.last_command_s + self.params["FS_TIMEOUT_S"]:
            self._fire(FsEvent.TIMEOUT, self.vehicle.t_s)

    @property
    def gcs_sysid(self) -> int:
        return round(self.params[self.GCS_SYSID_PARAM])

    def sample(self) -> VehicleSample:
        """The vehicle's state now (cached per plant step: several messages share it)."""
        if self._sample is None or self._sample_step != self.vehicle.steps:
            self._sample = self.vehicle.sample()
            self._sample_step = self.vehicle.steps
        return self._sample

    def _fire(self, event: FsEvent, now_s: float) -> None:
        old = self.mode
        new = FAILSAFE_TRANSITIONS[old].get(event, old)
        self.mode = new
        if old is new:
            return
        if new is Mode.FAILSAFE:
            self.counters.failsafe_entries += 1
            self.vehicle.command(1.0)
            self._statustext(mavlink.MAV_SEVERITY_WARNING,
                             f"failsafe: no command for {self.params['FS_TIMEOUT_S']:g} s, holding 1 g")
        elif old is Mode.FAILSAFE:
            self.counters.failsafe_exits += 1
            self._statustext(mavlink.MAV_SEVERITY_NOTICE, "failsafe cleared: remote n_yc resumed")
        else:
            self._statustext(mavlink.MAV_SEVERITY_INFO, "remote n_yc control active")
        self._send(self._heartbeat())  # a mode change is announced at once

    # ---------------------------------------------------------------- input

    def receive(self, now_s: float, datagram: bytes, channel: str = "udp") -> None:
        """One datagram: every frame in it is handled; leftover bytes count as bad (frames
        never span datagrams), and the parser starts clean for the next datagram."""
        self._advance_to(now_s)
        self.from_gcs = False
        parser = self._parser(channel)
        bad = self._feed(now_s, parser, datagram)
        if parser.buf_len() > 0:
            bad += 1
        _reset(parser)
        if bad:
            self.counters.rx_bad += bad
            self.counters.rx_bad_datagrams += 1

    def receive_stream(self, now_s: float, chunk: bytes, channel: str) -> None:
        """Bytes from a stream (TCP): the parser keeps partial frames across chunks."""
        self._advance_to(now_s)
        bad = self._feed(now_s, self._parser(channel), chunk)
        if bad:
            self.counters.rx_bad += bad
            self.counters.rx_bad_datagrams += 1

    @property
    def signing_streams(self) -> dict[tuple[int, int, int], int]:
        """The replay table every channel shares: (link_id, sysid, compid) -> last timestamp."""
        return self._signing_streams

    def restore_signing_streams(self, streams: dict[tuple[int, int, int], int]) -> None:
        """Take a saved replay table (after a restart): frames older than it are replays."""
        for k, ts in streams.items():
            self._signing_streams[k] = max(ts, self._signing_streams.get(k, 0))

    def close_channel(self, channel: str) -> None:
        self._parsers.pop(channel, None)

    def _parser(self, channel: str) -> mavlink.MAVLink:
        p = self._parsers.get(channel)
        if p is None:
            p = mavlink.MAVLink(None, self.sysid, self.compid)
            p.robust_parsing = True
            if self.signing_key is not None:
                signing.enable(p, self.signing_key, self.boot_unix_s + self.t_s, sign_outgoing=False)
                # one replay table for the process: a frame accepted on one channel (UDP, a
                # TCP client) is a replay on every other, including a fresh TCP connection
                p.signing.stream_timestamps = self._signing_streams
            self._parsers[channel] = p
        return p

    def _feed(self, now_s: float, parser: mavlink.MAVLink, data: bytes) -> int:
        """Parse and dispatch; returns the number of bad pieces."""
        self.counters.rx_bytes += len(data)
        bad = 0
        try:
            msgs = parser.parse_buffer(data) or []
        except Exception:  # robust_parsing should prevent this; a peer's bytes never kill us
            _reset(parser)
            return 1
        for m in msgs:
            if isinstance(m, mavlink.MAVLink_bad_data):
                if self.signing_key is not None and signing.is_signature_rejection(m):
                    why = signing.count_rejection(self.signing_counters, bytes(m.data), self.signing_key)
                    self.counters.reject(f"signing_{why}")
                    self.counters.signing = self.signing_counters.as_dict()
                else:
                    bad += 1
                continue
            if self.signing_key is not None and m.get_signed():
                self.signing_counters.accepted_signed += 1
                self.counters.signing = self.signing_counters.as_dict()
            self.counters.rx_frames += 1
            if m.get_srcSystem() == self.gcs_sysid:
                self.from_gcs = True  # a valid frame from our station: its address may be the peer
            handler = None if isinstance(m, mavlink.MAVLink_unknown) else self._handlers.get(m.get_type())
            if handler is None:
                self.counters.rx_unknown += 1
                continue
            try:
                handler(now_s, m)
            except Exception:  # a field combination we did not foresee: count, drop, go on
                bad += 1
        return bad

    def _for_us(self, m) -> bool:
        ok = getattr(m, "target_system", 0) in (0, self.sysid) and \
            getattr(m, "target_component", 0) in (0, self.compid)
        if not ok:
            self.counters.rx_not_for_us += 1
        return ok

    # ---------------------------------------------------------------- flight command

    def _on_set_attitude_target(self, now_s: float, m) -> None:
        c = self.counters
        if m.get_srcSystem() != self.gcs_sysid:
            return c.reject("wrong_source")
        if m.target_system != self.sysid or m.target_component not in (0, self.compid):
            return c.reject("wrong_target")
        if m.type_mask & mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE:
            return c.reject("pitch_rate_ignored")
        q = m.body_pitch_rate
        if not math.isfinite(q):
            return c.reject("non_finite")
        x = self.vehicle.x
        if not (math.isfinite(x[V]) and x[V] > 1.0 and math.isfinite(x[GAMMA])):
            return c.reject("vehicle_state")
        n_yc = pitch_rate_to_n_yc(q, x[V], x[GAMMA])
        lo, hi = self.limits.n_yc_min_g, self.limits.n_yc_max_g
        if not lo <= n_yc <= hi:
            c.commands_clamped += 1
            n_yc = min(max(n_yc, lo), hi)
        self.vehicle.command(n_yc)
        c.commands_accepted += 1
        self.last_command_s = now_s
        self._fire(FsEvent.COMMAND, now_s)

    def _on_named_value_float(self, now_s: float, m) -> None:
        if m.get_srcSystem() == self.gcs_sysid and m.name == NYC_NAME and math.isfinite(m.value):
            self.counters.nyc_logged += 1
            self.last_nyc_logged = m.value

    # ---------------------------------------------------------------- time sync

    def _on_timesync(self, now_s: float, m) -> None:
        if m.tc1 != 0:
            return  # a reply to someone's request: we send none
        # tc1: our clock (ns since boot) at reception; ts1 mirrored. This dialect's TIMESYNC
        # has no target_system/component fields, so the reply is a broadcast.
        self._send(self._tx.timesync_encode(int(now_s * 1e9), m.ts1))

    # ---------------------------------------------------------------- commands

    def _on_command(self, now_s: float, m) -> None:
        if not self._for_us(m):
            return
        cmd = m.command
        # param1 is a float on the wire: NaN or 1e30 must not raise (int()) or match a stream
        msg_id = int(m.param1) if math.isfinite(m.param1) and 0 <= m.param1 < 2**24 else -1
        if cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._cmd_set_interval(msg_id, m.param2)
        elif cmd == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
            result = self._cmd_get_interval(msg_id)
        elif cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            result = self._cmd_request_message(msg_id)
        elif cmd == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            result = self._cmd_request_message(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        else:
            result = self._personality_command(now_s, m)
        self._send(self._tx.command_ack_encode(cmd, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()))

    def _personality_command(self, now_s: float, m) -> int:
        return mavlink.MAV_RESULT_UNSUPPORTED

    def _streamable(self, msg_id: int) -> bool:
        return msg_id in STREAMS

    def _cmd_set_interval(self, msg_id: int, interval_us: float) -> int:
        if not self._streamable(msg_id):
            return mavlink.MAV_RESULT_UNSUPPORTED
        if not math.isfinite(interval_us):
            return mavlink.MAV_RESULT_DENIED
        if interval_us == 0:
            interval_s = self._default_interval_s(msg_id)
        elif interval_us < 0:
            interval_s = None
        else:
            interval_s = interval_us * 1e-6
        if self._interval_refusal(msg_id, interval_s) is not None:
            return mavlink.MAV_RESULT_DENIED
        self._set_interval(msg_id, interval_s)
        return mavlink.MAV_RESULT_ACCEPTED

    def _interval_refusal(self, msg_id: int, interval_s: float | None) -> str | None:
        """Why a stream may not run at ``interval_s`` (None: off), or None."""
        if interval_s is None:
            return "peers need the heartbeat" if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT else None
        if not self.vehicle.dt_s - EPS_S <= interval_s <= MAX_INTERVAL_S:
            return f"interval must lie in [{self.vehicle.dt_s:g}, {MAX_INTERVAL_S:g}] s"
        total = sum(1.0 / iv for k, iv in self._interval_s.items() if iv is not None and k != msg_id)
        if total + 1.0 / interval_s > STREAM_BUDGET_HZ + 1e-6:
            return f"all streams together at most {STREAM_BUDGET_HZ:g} Hz"
        return None

    def _cmd_get_interval(self, msg_id: int) -> int:
        if msg_id not in STREAMS:
            return mavlink.MAV_RESULT_UNSUPPORTED
        iv = self._interval_s[msg_id]
        self._send(self._tx.message_interval_encode(msg_id, -1 if iv is None else round(iv * 1e6)))
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_request_message(self, msg_id: int) -> int:
        if msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self._send(self._autopilot_version())
        elif msg_id in STREAMS:
            self._send(self._build(msg_id))
        else:
            return mavlink.MAV_RESULT_UNSUPPORTED
        return mavlink.MAV_RESULT_ACCEPTED

    def interval_s(self, msg_id: int) -> float | None:
        """Current interval of a stream [s]; None when disabled."""
        return self._interval_s[msg_id]

    def _default_interval_s(self, msg_id: int) -> float | None:
        hz = getattr(self.cfg.rates, STREAMS[msg_id][0])
        return 1.0 / hz if hz > 0 else None

    def _set_interval(self, msg_id: int, interval_s: float | None) -> None:
        self._interval_s[msg_id] = interval_s
        # due times on a grid of the interval: streams of one rate stay in phase whenever
        # (and in whatever order, through a jittery uplink) their requests arrived, so a
        # station can pair LOCAL_POSITION_NED and HIGHRES_IMU of the same instant
        t = self.t_s
        self._next_due_s[msg_id] = t if interval_s is None else math.ceil(t / interval_s - 1e-9) * interval_s
        self.params[STREAMS[msg_id][1]] = 0.0 if interval_s is None else 1.0 / interval_s

    # ---------------------------------------------------------------- parameters

    def _param_table(self) -> list[Param]:
        top = float(self._rate_hz)
        table = [
            Param("FS_TIMEOUT_S", 0.05, 60.0, announce=True),
            Param("GCS_SYSID", 1, 255, integer=True, signed_only=True, announce=True),
            Param("SYSID_THISMAV", 1, 255, integer=True, read_only=True),
            Param("PLANT_RATE_HZ", 0, 1e6, read_only=True),
            Param("NYC_MIN_G", -100, 100, read_only=True),
            Param("NYC_MAX_G", -100, 100, read_only=True),
        ]
        for msg_id, (_, name) in STREAMS.items():
            lo = 0.1 if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT else 0.0
            table.append(Param(name, lo, top))
        return table

    def _init_param_values(self) -> None:
        p = self.params
        p["FS_TIMEOUT_S"] = self.cfg.failsafe.timeout_s
        p[self.GCS_SYSID_PARAM] = float(self.cfg.mavlink.gcs_sysid)
        p["SYSID_THISMAV"] = float(self.sysid)
        p["PLANT_RATE_HZ"] = float(self._rate_hz)
        p["NYC_MIN_G"] = self.limits.n_yc_min_g
        p["NYC_MAX_G"] = self.limits.n_yc_max_g

    def _param_value(self, index: int):
        p = self._params[index]
        return self._tx.param_value_encode(p.name.encode(), self.params[p.name], mavlink.MAV_PARAM_TYPE_REAL32,
                                           len(self._params), index)

    def _param_index(self, name: str) -> int | None:
        for i, p in enumerate(self._params):
            if p.name == name:
                return i
        return None

    def _on_param_request_list(self, now_s: float, m) -> None:
        if not self._for_us(m):
            return
        if not self._param_lists.allow(now_s):  # each request is answered with every parameter
            self.counters.replies_suppressed += 1
            return
        for i in range(len(self._params)):
            self._send(self._param_value(i))

    def _on_param_request_read(self, now_s: float, m) -> None:
        if not self._for_us(m):
            return
        i = m.param_index if m.param_index >= 0 else self._param_index(_text(m.param_id))
        if i is not None and 0 <= i < len(self._params):
            self._send(self._param_value(i))

    def _on_param_set(self, now_s: float, m) -> None:
        if not self._for_us(m):
            return
        i = self._param_index(_text(m.param_id))
        if i is None:
            return  # unknown id: no PARAM_VALUE, as the protocol says
        p = self._params[i]
        value = float(m.param_value)
        why = p.check(value)
        if why is None and m.get_srcSystem() != self.gcs_sysid:
            why = "only the GCS may set parameters"
        if why is None and p.signed_only and not m.get_signed():
            why = "needs a signed link"  # a valid signature implies the key: see _parser
        if why is None:
            why = self._stream_param_refusal(p.name, value)
        if why is None:
            self._apply_param(p.name, value)
            self.counters.params_set += 1
            if p.announce:
                self._statustext(mavlink.MAV_SEVERITY_NOTICE,
                                 f"{p.name} set to {value:g} by sysid {m.get_srcSystem()}")
        else:
            self.counters.params_refused += 1
            if self._refusal_texts.allow(now_s):  # a flood of refusals is not echoed as a flood
                self._statustext(mavlink.MAV_SEVERITY_WARNING, f"{p.name}: {why}")
            else:
                self.counters.replies_suppressed += 1
        self._send(self._param_value(i))  # the current value, changed or not

    def _stream_param_refusal(self, name: str, value: float) -> str | None:
        for msg_id, (_, pname) in STREAMS.items():
            if pname == name:
                return self._interval_refusal(msg_id, None if value == 0 else 1.0 / value)
        return None

    def _apply_param(self, name: str, value: float) -> None:
        for msg_id, (_, pname) in STREAMS.items():
            if pname == name:
                self._set_interval(msg_id, None if value == 0 else 1.0 / value)
                return
        self.params[name] = value

    # ---------------------------------------------------------------- output

    def poll(self, now_s: float) -> list[bytes]:
        """Advance the plant to ``now_s``; return the frames due: replies first, then the
        telemetry streams whose interval has elapsed on the vehicle clock."""
        self._advance_to(now_s)
        if self.signing_key is not None:
            signing.refresh(self._tx, self.boot_unix_s + now_s)
        t = self.t_s
        for msg_id, iv in self._interval_s.items():
            if iv is None or self._next_due_s[msg_id] > t + EPS_S:
                continue
            self._send(self._build(msg_id))
            nxt = self._next_due_s[msg_id] + iv
            self._next_due_s[msg_id] = nxt if nxt > t + EPS_S else t + iv  # late: skip, no burst
        frames, self._out.frames = self._out.frames, []
        self.counters.tx_frames += len(frames)
        return frames

    def _send(self, msg) -> None:
        if has_non_finite_field(msg):
            self.counters.tx_non_finite += 1
            return
        self._tx.send(msg)

    def _statustext(self, severity: int, text: str) -> None:
        self._send(self._tx.statustext_encode(severity, text.encode()[:50]))

    def _build(self, msg_id: int):
        # by name, so a personality (subclass) can override a builder
        return getattr(self, self._builders[msg_id].__name__)()

    # ---- message builders (all read the current vehicle sample)

    def _heartbeat(self):
        return self._tx.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, BASE_MODE,
                                         int(self.mode), SYSTEM_STATUS[self.mode], 3)

    def _sys_status(self):
        c = self.counters
        total = c.rx_frames + c.rx_bad
        drop = _int(1e4 * c.rx_bad / total, 0, 10000) if total else 0
        health = SENSORS if self.vehicle.is_finite() else 0
        return self._tx.sys_status_encode(SENSORS, SENSORS, health, _int(self.load_permille, 0, 1000),
                                          65535, -1, -1, drop, c.rx_bad % 65536, 0, 0, 0, 0)

    def _system_time(self):
        t = self.t_s
        return self._tx.system_time_encode(_int((self.boot_unix_s + t) * 1e6, 0, 2**64 - 1), _ms(t))

    def _attitude(self):
        s = self.sample()
        return self._tx.attitude_encode(_ms(s.t_s), 0.0, s.pitch_rad, 0.0, 0.0, s.q_radps, 0.0)

    def _attitude_quaternion(self):
        s = self.sample()
        half = 0.5 * s.pitch_rad
        return self._tx.attitude_quaternion_encode(_ms(s.t_s), math.cos(half), 0.0, math.sin(half), 0.0,
                                                   0.0, s.q_radps, 0.0)

    def specific_force_body_mps2(self, s: VehicleSample) -> tuple[float, float, float]:
        """What an accelerometer at the c.g. reads, body FRD [m/s^2] (docs/protocol.md).

        The model puts thrust along the velocity (its V-dot is (T - D)/m - g sin(gamma)), lift
        normal to it: in wind axes the specific force is (T - D)/m forward and n_y g up. Rotated
        into body axes by alpha: x = f_w cos(a) + n_y g sin(a), z = -(n_y g cos(a) - f_w sin(a)).
        Level trim: (g sin(alpha), 0, -g cos(alpha)), i.e. zacc ~ -1000 mG."""
        p = self.vehicle.params
        rho = density_kgpm3(p.atmosphere, s.H_m)
        _, cd, _ = coefficients(self._aero, s.alpha_rad, s.elevator_rad, s.mach)
        drag_n = 0.5 * rho * s.V_mps ** 2 * p.airframe.wing_area_m2 * cd
        f_w = (s.thrust_n - drag_n) / p.airframe.mass_kg
        f_n = s.n_y_g * G_MPS2
        ca, sa = math.cos(s.alpha_rad), math.sin(s.alpha_rad)
        return f_w * ca + f_n * sa, 0.0, -(f_n * ca - f_w * sa)

    def _air_data(self, s: VehicleSample) -> tuple[float, float, float]:
        """(static pressure hPa, dynamic pressure hPa, temperature degC) of the model atmosphere."""
        atm = self.vehicle.params.atmosphere
        rho = density_kgpm3(atm, s.H_m)
        temp_k = max(atm.sea_level_temp_k - atm.lapse_rate_kpm * min(s.H_m, 11000.0), 150.0)
        return rho * R_AIR_JPKGK * temp_k / 100.0, 0.5 * rho * s.V_mps ** 2 / 100.0, temp_k - 273.15

    def _highres_imu(self):
        s = self.sample()
        ax, ay, az = self.specific_force_body_mps2(s)
        p_static, p_dyn, temp_c = self._air_data(s)
        return self._tx.highres_imu_encode(_us(s.t_s), ax, ay, az, 0.0, s.q_radps, 0.0, 0.0, 0.0, 0.0,
                                           p_static, p_dyn, s.H_m, temp_c, HIGHRES_FIELDS)

    def _scaled_imu(self):
        s = self.sample()
        ax, ay, az = (_int(a / G_MPS2 * 1000.0, *INT16) for a in self.specific_force_body_mps2(s))
        temp_c = self._air_data(s)[2]
        return self._tx.scaled_imu_encode(_ms(s.t_s), ax, ay, az, 0, _int(s.q_radps * 1000.0, *INT16), 0,
                                          0, 0, 0, _int(temp_c * 100.0, *INT16) or 1)

    def _raw_imu(self):
        # ArduPilot fills RAW_IMU from IMU0 in mG, like SCALED_IMU (GCS_Common.cpp send_raw_imu)
        s = self.sample()
        ax, ay, az = (_int(a / G_MPS2 * 1000.0, *INT16) for a in self.specific_force_body_mps2(s))
        return self._tx.raw_imu_encode(_us(s.t_s), ax, ay, az, 0, _int(s.q_radps * 1000.0, *INT16), 0, 0, 0, 0)

    def _velocity_ned_mps(self, s: VehicleSample) -> tuple[float, float, float]:
        return s.V_mps * math.cos(s.gamma_rad), 0.0, -s.V_mps * math.sin(s.gamma_rad)

    def _global_position_int(self):
        s = self.sample()
        pos = self.cfg.position
        lat = pos.lat_deg + math.degrees(self._north_m / EARTH_RADIUS_M)
        vn, ve, vd = self._velocity_ned_mps(s)
        return self._tx.global_position_int_encode(
            _ms(s.t_s), _int(lat * 1e7, *INT32), _int(pos.lon_deg * 1e7, *INT32), _int(s.H_m * 1000.0, *INT32),
            _int((s.H_m - pos.home_alt_m) * 1000.0, *INT32), _int(vn * 100.0, *INT16), _int(ve * 100.0, *INT16),
            _int(vd * 100.0, *INT16), 0)

    def _local_position_ned(self):
        s = self.sample()
        vn, ve, vd = self._velocity_ned_mps(s)
        return self._tx.local_position_ned_encode(_ms(s.t_s), self._north_m, 0.0, -(s.H_m - self._h0_m),
                                                  vn, ve, vd)

    def _vfr_hud(self):
        s = self.sample()
        vmax = self.vehicle.params.speed_hold.thrust_max_n
        throttle = _int(100.0 * s.thrust_n / vmax, 0, 100) if vmax > 0 else 0
        return self._tx.vfr_hud_encode(s.V_mps, s.V_mps * math.cos(s.gamma_rad), 0, throttle, s.H_m,
                                       s.V_mps * math.sin(s.gamma_rad))

    def _autopilot_version(self):
        return self._tx.autopilot_version_encode(CAPABILITIES, (0 << 24) | (1 << 16), 0, 0, 0,
                                                 [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)

    _builders = {
        mavlink.MAVLINK_MSG_ID_HEARTBEAT: _heartbeat,
        mavlink.MAVLINK_MSG_ID_SYS_STATUS: _sys_status,
        mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: _system_time,
        mavlink.MAVLINK_MSG_ID_ATTITUDE: _attitude,
        mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: _attitude_quaternion,
        mavlink.MAVLINK_MSG_ID_HIGHRES_IMU: _highres_imu,
        mavlink.MAVLINK_MSG_ID_SCALED_IMU: _scaled_imu,
        mavlink.MAVLINK_MSG_ID_RAW_IMU: _raw_imu,
        mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: _global_position_int,
        mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: _local_position_ned,
        mavlink.MAVLINK_MSG_ID_VFR_HUD: _vfr_hud,
    }


def _ms(t_s: float) -> int:
    return _int(t_s * 1e3, 0, 2**32 - 1)


def _us(t_s: float) -> int:
    return _int(t_s * 1e6, 0, 2**64 - 1)


def _text(value) -> str:
    if isinstance(value, (bytes, bytearray)):
        value = value.decode("ascii", "replace")
    return value.rstrip("\x00")


def _reset(parser: mavlink.MAVLink) -> None:
    """Forget any partial frame (a datagram boundary is a frame boundary)."""
    parser.buf = bytearray()
    parser.buf_index = 0
    parser.expected_length = mavlink.HEADER_LEN_V1 + 2
    parser.have_prefix_error = False


def make_emulated_vehicle(cfg_file: EmuFile, airframe, boot_unix_s: float = 0.0, rng=None,
                          signing_key: bytes | None = None) -> MavlinkVehicle:
    """Trim the airframe at its initial condition (uncertainty resolved with ``rng`` or the
    file's seed) and wrap it as a MAVLink autopilot of the configured personality."""
    import numpy as np

    from rps_vehicle_emu.vehicle.model import ResolvedUncertainty
    from rps_vehicle_emu.vehicle.trim import trim

    rng = np.random.default_rng(cfg_file.seed) if rng is None else rng
    unc = ResolvedUncertainty.resolve(cfg_file.uncertainty, rng)
    ic = airframe.initial
    tr = trim(airframe.params, unc, ic.V_mps, ic.H_m, ic.gamma_rad)
    vehicle = Vehicle(airframe.params, unc, tr, cfg_file.vehicle.plant_rate_hz)
    if cfg_file.personality == "ardupilot":
        from rps_vehicle_emu.emu.ardupilot import ArduPlaneVehicle

        return ArduPlaneVehicle(vehicle, cfg_file, airframe.limits, boot_unix_s, signing_key)
    return MavlinkVehicle(vehicle, cfg_file, airframe.limits, boot_unix_s, signing_key)
