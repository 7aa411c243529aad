"""The emulated autopilot as a pure sans-I/O core: MAVLink bytes in, MAVLink frames out.

``MavlinkVehicle`` composes the parts, each with one reason to change:

    wire            bytes <-> messages, signing, counters for malformed input  (emu/wire.py)
    streams         which telemetry runs how often, and when it is due         (emu/streams.py)
    telemetry       vehicle sample -> MAVLink messages                         (emu/telemetry.py)
    param_protocol  PARAM_REQUEST_* / PARAM_SET                                (emu/param_protocol.py)
    command_intake  SET_ATTITUDE_TARGET -> n_yc, with the hostile-input checks (emu/command_intake.py)
    commands        COMMAND_LONG/_INT: message intervals, requested messages   (emu/commands.py)
    modes           the failsafe state machine and mode tables                 (emu/modes.py)
    standard_modes  the modes by name: AVAILABLE_MODES, CURRENT_MODE           (emu/standard_modes.py)
    ftp             FILE_TRANSFER_PROTOCOL, not offered: a NAK to each request (emu/ftp.py)

and keeps what ties them: the plant clock, the mode, the dispatch table, the flight command.
The shell feeds it ``receive(now_s, datagram)`` (or ``receive_stream`` for TCP) and asks
``poll(now_s)`` for the frames to send; ``now_s`` is seconds since boot on the emulator's
clock and must not go backwards. The vehicle is stepped at its fixed plant rate up to
``now_s`` (integer step count, so no drift), telemetry is stamped with the vehicle clock.
Nothing in here raises on peer input: malformed bytes and unwanted messages are counted
(``counters``) and dropped.

Message set, units, sign conventions, custom_mode and the failsafe: docs/protocol.md.
"""

from __future__ import annotations

import math
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.mavlink.carrier import NYC_NAME
from rps_vehicle_emu.config import CommandLimits
from rps_vehicle_emu.emu.command_intake import addressing_refusal, rate_target
from rps_vehicle_emu.emu.commands import CommandProtocol
from rps_vehicle_emu.emu.config import EmuFile
from rps_vehicle_emu.emu.counters import Counters
from rps_vehicle_emu.emu import ftp
from rps_vehicle_emu.emu.modes import BASE_MODE, SYSTEM_STATUS, FsEvent, Mode, next_mode
from rps_vehicle_emu.emu.param_protocol import Param, ParamProtocol, rps_param_table
from rps_vehicle_emu.emu.standard_modes import CurrentModeSchedule, current_mode, requested
from rps_vehicle_emu.emu.streams import EPS_S, STREAMS, StreamSchedule
from rps_vehicle_emu.emu.telemetry import TelemetryComposer
from rps_vehicle_emu.emu.wire import Wire
from rps_vehicle_emu.vehicle.vehicle import Vehicle, VehicleSample

# messages whose target_system/component must be us (0: broadcast) before they are handled
ADDRESSED = frozenset({"COMMAND_LONG", "COMMAND_INT", "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET",
                       "FILE_TRANSFER_PROTOCOL"})


class MavlinkVehicle:
    """The vehicle as a MAVLink autopilot (the rps personality). Public: ``receive``,
    ``receive_stream``, ``poll``, ``counters``, ``mode``, ``vehicle``, ``interval_s(msg_id)``,
    ``params``. A personality subclasses the hooks: ``_param_table``, ``_init_param_values``,
    ``_streamable``, ``_heartbeat``, ``_after_step``, ``_on_set_attitude_target``,
    ``_personality_command``, ``_requested``, ``_send_current_mode``."""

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
        self.from_gcs = False  # the last datagram held a valid frame of our station (the shell's peer rule)
        self._rate_hz = 1.0 / vehicle.dt_s
        self.wire = Wire(self.counters, self.sysid, self.compid, boot_unix_s, signing_key)
        self.telemetry = TelemetryComposer(vehicle, self.wire.tx, self.counters, cfg.position, boot_unix_s)
        table = self._param_table()
        self.params: dict[str, float] = {p.name: 0.0 for p in table}
        self._init_param_values()
        self.streams = StreamSchedule(vehicle.dt_s, cfg.rates, self.params, lambda: self.vehicle.t_s)
        self.param_protocol = ParamProtocol(table, self.params, self.streams, self.wire, self.counters,
                                            self.GCS_SYSID_PARAM)
        self.commands = CommandProtocol(self.wire, self.streams, self._build, self.telemetry.autopilot_version,
                                        self._streamable, self._personality_command, self._requested)
        self.current_mode_schedule = CurrentModeSchedule()
        pp = self.param_protocol
        self._handlers: dict[str, Callable] = {
            "SET_ATTITUDE_TARGET": self._on_set_attitude_target,
            "NAMED_VALUE_FLOAT": self._on_named_value_float,
            "TIMESYNC": self._on_timesync,
            "COMMAND_LONG": self.commands.on_command,
            "COMMAND_INT": self.commands.on_command,
            "PARAM_REQUEST_LIST": pp.on_request_list,
            "PARAM_REQUEST_READ": pp.on_request_read,
            "PARAM_SET": pp.on_set,
            "FILE_TRANSFER_PROTOCOL": lambda now_s, m: ftp.refuse(m, self.wire, self.counters),
            "HEARTBEAT": lambda now_s, m: None,  # peers' heartbeats: nothing to do
        }

    # ---------------------------------------------------------------- parts, as the shell sees them

    @property
    def t_s(self) -> float:
        return self.vehicle.t_s

    @property
    def gcs_sysid(self) -> int:
        return self.param_protocol.gcs_sysid

    @property
    def load_permille(self) -> int:
        return self.telemetry.load_permille

    @load_permille.setter
    def load_permille(self, value: int) -> None:  # set by the shell (CPU load) for SYS_STATUS
        self.telemetry.load_permille = value

    @property
    def signing_key(self) -> bytes | None:
        return self.wire.signing_key

    @property
    def signing_counters(self):
        return self.wire.signing_counters

    @property
    def signing_streams(self) -> dict[tuple[int, int, int], int]:
        """The replay table every channel shares: (link_id, sysid, compid) -> last timestamp."""
        return self.wire.signing_streams

    def restore_signing_streams(self, streams: dict[tuple[int, int, int], int]) -> None:
        """Take a saved replay table (after a restart): frames older than it are replays."""
        self.wire.restore_signing_streams(streams)

    def close_channel(self, channel: str) -> None:
        self.wire.close_channel(channel)

    def interval_s(self, msg_id: int) -> float | None:
        """Current interval of a stream [s]; None when disabled."""
        return self.streams.interval_s(msg_id)

    def sample(self) -> VehicleSample:
        """The vehicle's state now (cached per plant step: several messages share it)."""
        return self.telemetry.sample()

    # ---------------------------------------------------------------- clock, plant, mode

    def _advance_to(self, now_s: float) -> None:
        """Step the plant to ``now_s``, one step at a time, firing the failsafe on the step
        where the command timeout expires."""
        v = self.vehicle
        target = math.floor(now_s * self._rate_hz + EPS_S)
        while v.steps < target:
            v.advance(1)
            self.telemetry.after_step()
            self._after_step()

    def _after_step(self) -> None:
        """Once per plant step (the personality's own laws live here)."""
        if self.mode is Mode.REMOTE and self.vehicle.t_s + EPS_S >= self.last_command_s + self.params["FS_TIMEOUT_S"]:
            self._fire(FsEvent.TIMEOUT, self.vehicle.t_s)

    def _fire(self, event: FsEvent, now_s: float) -> None:
        old = self.mode
        new = self.mode = next_mode(old, event)
        if old is new:
            return
        if new is Mode.FAILSAFE:
            self.counters.failsafe_entries += 1
            self.vehicle.command(1.0)
            self.wire.statustext(mavlink.MAV_SEVERITY_WARNING,
                                 f"failsafe: no command for {self.params['FS_TIMEOUT_S']:g} s, holding 1 g")
        elif old is Mode.FAILSAFE:
            self.counters.failsafe_exits += 1
            self.wire.statustext(mavlink.MAV_SEVERITY_NOTICE, "failsafe cleared: remote n_yc resumed")
        else:
            self.wire.statustext(mavlink.MAV_SEVERITY_INFO, "remote n_yc control active")
        self.wire.send(self._heartbeat())  # a mode change is announced at once
        self._send_current_mode()

    def _heartbeat(self):
        return self.wire.tx.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, BASE_MODE,
                                             int(self.mode), SYSTEM_STATUS[self.mode], 3)

    # ---------------------------------------------------------------- input

    def receive(self, now_s: float, datagram: bytes, channel: str = "udp") -> None:
        """One datagram: every frame in it is handled; leftover bytes count as bad (frames
        never span datagrams), and the parser starts clean for the next datagram."""
        self._advance_to(now_s)
        self.from_gcs = False
        self.wire.receive(self.t_s, datagram, channel, lambda m: self._dispatch(now_s, m))

    def receive_stream(self, now_s: float, chunk: bytes, channel: str) -> None:
        """Bytes from a stream (TCP): the parser keeps partial frames across chunks."""
        self._advance_to(now_s)
        self.wire.receive_stream(self.t_s, chunk, channel, lambda m: self._dispatch(now_s, m))

    def _dispatch(self, now_s: float, m) -> bool:
        """Hand one decoded message to its handler; False if the handler failed."""
        if m.get_srcSystem() == self.gcs_sysid:
            self.from_gcs = True  # a valid frame from our station: its address may be the peer
        name = m.get_type()
        handler = None if isinstance(m, mavlink.MAVLink_unknown) else self._handlers.get(name)
        if handler is None:
            self.counters.rx_unknown += 1
            return True
        try:
            if name not in ADDRESSED or self._for_us(m):
                handler(now_s, m)
        except Exception:  # a field combination we did not foresee: count, drop, go on
            return False
        return True

    def _for_us(self, m) -> bool:
        ok = getattr(m, "target_system", 0) in (0, self.sysid) and \
            getattr(m, "target_component", 0) in (0, self.compid)
        if not ok:
            self.counters.rx_not_for_us += 1
        return ok

    # ---------------------------------------------------------------- flight command

    def _on_set_attitude_target(self, now_s: float, m) -> None:
        c = self.counters
        why = addressing_refusal(m, self.sysid, self.compid, self.gcs_sysid)
        if why is not None:
            return c.reject(why)
        intake = rate_target(m, self.vehicle.x, self.limits)
        if intake.reject is not None:
            return c.reject(intake.reject)
        c.commands_clamped += intake.clamped
        self.vehicle.command(intake.value)
        c.commands_accepted += 1
        self.last_command_s = now_s
        self._fire(FsEvent.COMMAND, now_s)

    def _on_named_value_float(self, now_s: float, m) -> None:
        if m.get_srcSystem() == self.gcs_sysid and m.name == NYC_NAME and math.isfinite(m.value):
            self.counters.nyc_logged += 1
            self.last_nyc_logged = m.value

    def _on_timesync(self, now_s: float, m) -> None:
        if m.tc1 != 0:
            return  # a reply to someone's request: we send none
        # tc1: our clock (ns since boot) at reception; ts1 mirrored. This dialect's TIMESYNC
        # has no target_system/component fields, so the reply is a broadcast.
        self.wire.send(self.wire.tx.timesync_encode(int(now_s * 1e9), m.ts1))

    # ---------------------------------------------------------------- personality hooks

    def _personality_command(self, now_s: float, m) -> int:
        return mavlink.MAV_RESULT_UNSUPPORTED

    def _streamable(self, msg_id: int) -> bool:
        return msg_id in STREAMS

    def _requested(self, msg_id: int, param2: float) -> int | None:
        """MAV_CMD_REQUEST_MESSAGE of a message that is no stream (AVAILABLE_MODES, CURRENT_MODE):
        sent, and the result; None when the personality has no such message."""
        return requested(msg_id, param2, self.mode, self.wire.send)

    def _send_current_mode(self) -> None:
        self.current_mode_schedule.sent(self.t_s)
        self.wire.send(current_mode(self.mode))

    # ---------------------------------------------------------------- parameters

    def _param_table(self) -> list[Param]:
        return rps_param_table(self._rate_hz)

    def _init_param_values(self) -> None:
        p = self.params
        p["FS_TIMEOUT_S"] = self.cfg.failsafe.timeout_s
        p[self.GCS_SYSID_PARAM] = float(self.cfg.mavlink.gcs_sysid)
        p["SYSID_THISMAV"] = float(self.sysid)
        p["PLANT_RATE_HZ"] = float(self._rate_hz)
        p["NYC_MIN_G"] = self.limits.n_yc_min_g
        p["NYC_MAX_G"] = self.limits.n_yc_max_g

    # ---------------------------------------------------------------- output

    def poll(self, now_s: float) -> list[bytes]:
        """Advance the plant to ``now_s``; return the frames due: replies first, then the
        telemetry streams whose interval has elapsed on the vehicle clock."""
        self._advance_to(now_s)
        self.wire.refresh_signing(now_s)
        for msg_id in self.streams.due(self.t_s):
            self.wire.send(self._build(msg_id))
        if self.current_mode_schedule.due(self.t_s):
            self._send_current_mode()
        return self.wire.take_frames()

    def _build(self, msg_id: int):
        if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            return self._heartbeat()  # the mode's, so the personality's
        return self.telemetry.build(msg_id)
