"""What every autopilot adapter promises (pure: no sockets, no clock; ``now_s`` is passed in).

The station computes one thing, a normal-load command n_yc. An adapter turns it into the
messages a given autopilot flies, says which telemetry it needs, and how to hand control over
and back (the mode change). The GcsProcess shell is the only caller.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol


@dataclass(frozen=True)
class VehicleView:
    """What an adapter may know about the vehicle when it builds a command."""

    target_system: int
    target_component: int
    speed_mps: float  # airspeed (or |v|)
    gamma_rad: float  # flight-path angle the station predicts for the command's arrival
    pitch_rad: float | None  # latest measured ATTITUDE.pitch (delayed by the downlink), None if none yet
    roll_rad: float = 0.0
    airspeed_mps: float | None = None  # latest measured airspeed (VFR_HUD), None if none yet


class Adapter(Protocol):
    name: str
    holds_on_silence: bool  # True: keep commanding 1 g when telemetry stops; False: stop streaming
    pairing_tol_s: float  # how far apart the kinematics and load timestamps of one sample may be
    wanted: tuple[int, ...]  # telemetry message ids to request with SET_MESSAGE_INTERVAL
    kinematics_msg: str  # the message gamma and V come from (LOCAL_POSITION_NED, GLOBAL_POSITION_INT)
    load_msg: str  # the message n_y comes from (HIGHRES_IMU, SCALED_IMU, RAW_IMU)
    mode_delay_s: float  # stream commands this long before asking for the mode (PX4 offboard rule)
    flying_pitch: bool  # False while the autopilot still flies pitch itself (a roll-out first)
    # what the summary reports (None where the adapter has no such part: AdapterBase's defaults)
    theta_cmd_rad: float | None
    clamped: int | None
    rejected_nonfinite: int | None
    protections: int | None
    speed_hold: Any

    def pitch_taken_now(self) -> bool:
        """True once, on the tick the adapter took pitch over from the autopilot."""

    def command_frames(self, now_s: float, n_yc_g: float, view: VehicleView) -> list:
        """The messages that carry n_yc this control tick."""

    def reset(self) -> None:
        """Streaming stopped: forget any integrator state, restart from the measurement next time."""

    def engage_frames(self, view: VehicleView) -> list:
        """Ask the autopilot for the mode in which it follows the stream ([] if none needed)."""

    def is_engaged_mode(self, custom_mode: int | None) -> bool:
        """Does HEARTBEAT.custom_mode say the autopilot follows the stream?"""

    def disengage_frames(self, view: VehicleView, previous_mode: int | None) -> list:
        """Hand control back (to ``previous_mode``, the custom_mode before engaging), or []."""

    # Real autopilots' adapters are also an rps_gcs.adapters.envelope.Envelope (the process
    # checks with isinstance):
    # params_wanted: tuple[str, ...]  autopilot parameters to read before engaging
    # apply_param(name, value) -> bool; missing_params() -> tuple[str, ...]  (engage waits for none)
    # protecting: bool  the adapter's own envelope protection (stall) is flying, not the station


class AdapterBase:
    """The defaults every adapter shares, declared once: a subclass names only what its
    autopilot does differently (the telemetry it streams, how it stamps, its mode rules)."""

    name = "base"
    holds_on_silence = False
    pairing_tol_s = 0.003
    wanted: tuple[int, ...] = ()
    kinematics_msg = "LOCAL_POSITION_NED"  # the endpoint builds gamma and V from this one
    load_msg = "HIGHRES_IMU"  # and n_y from this one
    mode_delay_s = 0.0
    # False while the autopilot flies pitch itself (the ardupilot adapter's roll-out after
    # engaging): the station then holds level 1 g, and takes the reference up when it turns True
    flying_pitch = True
    # what the summary reports of an adapter; None: this adapter has no such part
    theta_cmd_rad: float | None = None  # the pitch it last commanded (a pitch-angle carrier)
    clamped: int | None = None  # commands cut by its limits
    rejected_nonfinite: int | None = None  # ticks with a non-finite input
    protections: int | None = None  # times its stall protection took over
    speed_hold = None  # rps_gcs.control.speed_hold.SpeedHold: its throttle loop, if it flies one

    def pitch_taken_now(self) -> bool:
        """True once, on the tick the adapter took pitch over (never for one that always has it)."""
        return False

    def reset(self) -> None:
        pass

    def engage_frames(self, view: VehicleView) -> list:
        return []

    def is_engaged_mode(self, custom_mode: int | None) -> bool:
        return True

    def disengage_frames(self, view: VehicleView, previous_mode: int | None) -> list:
        return []
