"""The emulator's ArduPlane personality: ``rps-emu --personality ardupilot``.

The same airframe and CAS as the rps personality, wearing ArduPlane's MAVLink behaviour as
read from the ArduPilot source (docs/protocol.md, "ArduPlane personality", cites each file):

- HEARTBEAT: MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_ARDUPILOTMEGA, custom_mode = the ArduPlane mode
  number (ArduPlane/mode.h), base_mode as GCS_MAVLINK_Plane::base_mode() builds it;
- mode changes by MAV_CMD_DO_SET_MODE (param1 CUSTOM_MODE_ENABLED, param2 the mode) or SET_MODE,
  answered with COMMAND_ACK (command = 11 for SET_MODE, as ArduPilot does);
- SET_ATTITUDE_TARGET only in GUIDED, with ArduPlane's ANGLE semantics: the inverted type_mask
  decides which Euler angles of q are taken; body-rate values are ignored; pitch is clipped to
  [PTCH_LIM_MIN_DEG, PTCH_LIM_MAX_DEG]; a forced pitch lapses GUID_TIMEOUT s after the last
  message, then ArduPlane flies its own navigation pitch (TECS) - emulated as level 1 g;
- telemetry in ArduPilot's set and units: ATTITUDE, GLOBAL_POSITION_INT, VFR_HUD, SCALED_IMU and
  RAW_IMU in mG; no HIGHRES_IMU (not in default ArduPilot builds).

The pitch angle is flown by a documented pitch-attitude loop of the emulator's own (ArduPlane's
is a PID on pitch error plus TECS; ours only has to be a reasonable, bounded stand-in):

    n_yc = cos(gamma) + (V / g) * k_theta * (theta_cmd - theta),   clamped to the airframe limits

Stricter than ArduPlane on purpose: SET_ATTITUDE_TARGET and mode changes are accepted only from
SYSID_MYGCS (MAV_GCS_SYSID in ArduPilot 4.7+). ArduPlane itself gates only MANUAL_CONTROL and
RC_CHANNELS_OVERRIDE by sysid; use signing to protect a real one.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from rps_vehicle_emu.emu.command_intake import CommandVerdict, addressing_refusal, clamp, whole_param
from rps_vehicle_emu.emu.mavlink_vehicle import MavlinkVehicle
from rps_vehicle_emu.emu.modes import FIXED_WING_MODES, GUIDED, PLANE_MODES, Mode, plane_base_mode
from rps_vehicle_emu.emu.param_protocol import Param
from rps_vehicle_emu.emu.streams import EPS_S
from rps_vehicle_emu.vehicle.model import ALPHA, GAMMA, V
from rps_gcs.constants import G_MPS2

# ArduPilot's default telemetry does not include these (HIGHRES_IMU needs a build option)
NOT_STREAMABLE = {mavlink.MAVLINK_MSG_ID_HIGHRES_IMU}


def taken_axes(type_mask: int) -> tuple[bool, bool, bool]:
    """(roll, pitch, yaw) ArduPlane takes from q (ArduPlane/GCS_Mavlink.cpp: the mask is
    inverted, then ``attitude_mask = inverted & 0b10000111``; bit 7 set means all three)."""
    att = (type_mask ^ 0xFF) & 0b10000111
    return bool(att & 0b10000001), bool(att & 0b10000010), bool(att & 0b10000100)


def euler_pitch(q: list[float]) -> float:
    """AP_Math Quaternion::get_euler_pitch: asin(2 (q1 q3 - q2 q4)) with q = (w, x, y, z)."""
    w, x, y, z = q
    return math.asin(max(-1.0, min(1.0, 2.0 * (w * y - x * z))))


def pitch_target(m, plane_mode: int, lo_rad: float, hi_rad: float) -> CommandVerdict:
    """ArduPlane's ANGLE semantics for SET_ATTITUDE_TARGET: only in GUIDED, the pitch of q
    when the inverted type_mask takes it, clipped to [PTCH_LIM_MIN_DEG, PTCH_LIM_MAX_DEG]."""
    if plane_mode != GUIDED:
        return CommandVerdict(reject="not_guided")  # ArduPlane: "don't screw up failsafes"
    _, take_pitch, _ = taken_axes(m.type_mask)
    if not take_pitch:
        return CommandVerdict(reject="pitch_not_taken")
    if not all(math.isfinite(v) for v in m.q) or abs(sum(v * v for v in m.q) - 1.0) > 0.1:
        return CommandVerdict(reject="bad_quaternion")
    return clamp(euler_pitch(list(m.q)), lo_rad, hi_rad)


class ArduPlaneVehicle(MavlinkVehicle):
    GCS_SYSID_PARAM = "SYSID_MYGCS"

    def __init__(self, *args, **kwargs):
        self.plane_mode = 5
        self.forced_pitch_rad: float | None = None
        self.forced_pitch_s: float | None = None
        super().__init__(*args, **kwargs)
        a = self.cfg.ardupilot
        self.plane_mode = a.initial_mode
        self.k_theta = a.k_theta_per_s
        self._handlers["SET_MODE"] = self._on_set_mode
        for msg_id in NOT_STREAMABLE:
            self.streams.set(msg_id, None)
        self.vehicle.command(1.0)

    # ---------------------------------------------------------------- parameters

    def _param_table(self) -> list[Param]:
        table = [p for p in super()._param_table() if p.name not in ("FS_TIMEOUT_S", "GCS_SYSID")]
        return [Param("SYSID_MYGCS", 1, 255, integer=True, signed_only=True, announce=True),
                Param("GUID_TIMEOUT", 0.1, 60.0, announce=True),
                Param("PTCH_LIM_MAX_DEG", 0.0, 90.0, announce=True),
                Param("PTCH_LIM_MIN_DEG", -90.0, 0.0, announce=True),
                # read by rps-gcs before it engages (roll limit; stall protection below AIRSPEED_MIN)
                Param("ROLL_LIMIT_DEG", 0.0, 90.0, read_only=True),
                Param("AIRSPEED_MIN", 0.0, 400.0, read_only=True)] + table

    def _init_param_values(self) -> None:
        a = self.cfg.ardupilot
        self.params["FS_TIMEOUT_S"] = a.guid_timeout_s  # unused; keeps the base class's reads valid
        super()._init_param_values()
        self.params.update(GUID_TIMEOUT=a.guid_timeout_s, PTCH_LIM_MAX_DEG=a.ptch_lim_max_deg,
                           PTCH_LIM_MIN_DEG=a.ptch_lim_min_deg, ROLL_LIMIT_DEG=45.0,
                           AIRSPEED_MIN=150.0)  # the emulated vehicle trims at 246 m/s

    def _streamable(self, msg_id: int) -> bool:
        return super()._streamable(msg_id) and msg_id not in NOT_STREAMABLE

    # ArduPlane names its modes by the number (MAVProxy, QGC and the station know the table): the
    # personality sends no AVAILABLE_MODES / CURRENT_MODE (the rps personality's standard_modes)
    def _requested(self, msg_id: int, param2: float) -> int | None:
        return None

    def _send_current_mode(self) -> None:
        pass

    # ---------------------------------------------------------------- modes

    def _set_plane_mode(self, mode: int) -> int:
        if mode not in FIXED_WING_MODES:
            return mavlink.MAV_RESULT_FAILED  # ArduPlane: unknown / not available -> failed
        if mode != self.plane_mode:
            self.plane_mode = mode
            self.forced_pitch_rad = self.forced_pitch_s = None
            self.mode = Mode.HOLD
            self.vehicle.command(1.0)
            self.wire.statustext(mavlink.MAV_SEVERITY_INFO, f"Mode {PLANE_MODES[mode]}")
            self.wire.send(self._heartbeat())
        return mavlink.MAV_RESULT_ACCEPTED

    def _personality_command(self, now_s: float, m) -> int:
        if m.command != mavlink.MAV_CMD_DO_SET_MODE:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if m.get_srcSystem() != self.gcs_sysid:
            self.counters.reject("wrong_source")
            return mavlink.MAV_RESULT_DENIED
        base_mode = whole_param(m.param1, 0, 0xFF)  # MAV_MODE_FLAG bits
        custom_mode = whole_param(m.param2, 0, 0xFFFFFFFF)  # uint32, as SET_MODE.custom_mode
        if base_mode is None or custom_mode is None:  # NaN, inf, 1e30, 2.5: invalid parameters
            self.counters.reject("bad_param")
            return mavlink.MAV_RESULT_DENIED
        if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return mavlink.MAV_RESULT_UNSUPPORTED
        return self._set_plane_mode(custom_mode)

    def _on_set_mode(self, now_s: float, m) -> None:
        if m.target_system != self.sysid:
            self.counters.rx_not_for_us += 1
            return
        if m.get_srcSystem() != self.gcs_sysid:
            self.counters.reject("wrong_source")
            result = mavlink.MAV_RESULT_DENIED
        elif not m.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            result = mavlink.MAV_RESULT_UNSUPPORTED
        else:
            result = self._set_plane_mode(int(m.custom_mode))
        self.wire.send(self.wire.tx.command_ack_encode(mavlink.MAVLINK_MSG_ID_SET_MODE, result, 0, 0,
                                                       m.get_srcSystem(), m.get_srcComponent()))

    # ---------------------------------------------------------------- the attitude target

    def _on_set_attitude_target(self, now_s: float, m) -> None:
        c = self.counters
        lo, hi = math.radians(self.params["PTCH_LIM_MIN_DEG"]), math.radians(self.params["PTCH_LIM_MAX_DEG"])
        why = addressing_refusal(m, self.sysid, self.compid, self.gcs_sysid)
        intake = pitch_target(m, self.plane_mode, lo, hi) if why is None else CommandVerdict(reject=why)
        if intake.reject is not None:
            return c.reject(intake.reject)
        c.commands_clamped += intake.clamped
        if self.forced_pitch_s is None:
            self.wire.statustext(mavlink.MAV_SEVERITY_INFO, "GUIDED: external pitch control")
            if self.mode is Mode.FAILSAFE:
                c.failsafe_exits += 1
        self.forced_pitch_rad, self.forced_pitch_s = intake.value, now_s
        self.mode = Mode.REMOTE
        self.last_command_s = now_s
        c.commands_accepted += 1

    def _after_step(self) -> None:
        if self.forced_pitch_s is None:
            return
        v = self.vehicle
        if v.t_s + EPS_S >= self.forced_pitch_s + self.params["GUID_TIMEOUT"]:
            # mode_guided.cpp: past the timeout ArduPlane flies calc_nav_pitch() (TECS); here: level 1 g
            self.forced_pitch_rad = self.forced_pitch_s = None
            self.mode = Mode.FAILSAFE
            self.counters.failsafe_entries += 1
            v.command(1.0)
            self.wire.statustext(mavlink.MAV_SEVERITY_WARNING,
                                 f"GUIDED: attitude target timeout {self.params['GUID_TIMEOUT']:g} s, level 1 g")
            return
        x = v.x
        theta = x[ALPHA] + x[GAMMA]
        n_yc = math.cos(x[GAMMA]) + x[V] / G_MPS2 * self.k_theta * (self.forced_pitch_rad - theta)
        v.command(min(max(n_yc, self.limits.n_yc_min_g), self.limits.n_yc_max_g))

    # ---------------------------------------------------------------- telemetry

    def _heartbeat(self):
        return self.wire.tx.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                             plane_base_mode(self.plane_mode), self.plane_mode,
                                             mavlink.MAV_STATE_ACTIVE, 3)


__all__ = ["ArduPlaneVehicle", "PLANE_MODES", "GUIDED", "taken_axes", "euler_pitch", "pitch_target"]
