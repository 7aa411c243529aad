"""HEARTBEAT.custom_mode as a name, for the three dialects the station flies (pure data).

- rps (MAV_AUTOPILOT_GENERIC, the emulator's own personality): docs/protocol.md, which the
  emulator also announces by MAVLink's standard modes protocol (AVAILABLE_MODES);
- ArduPlane (MAV_AUTOPILOT_ARDUPILOTMEGA): ArduPlane/mode.h, ``Mode::Number``;
- PX4 (MAV_AUTOPILOT_PX4): src/modules/commander/px4_custom_mode.h, main mode in bits 16-23 and
  sub mode in bits 24-31.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

# Numbers no other table claims: pymavlink's mode_string_v10 (so MAVProxy) names any non-PX4
# autopilot's custom_mode by ArduPilot's table for its MAV_TYPE (a fixed wing's 0, 1, 2 read as
# MANUAL, CIRCLE, STABILIZE), and ArduPilot's mode numbers are uint8; below 0x10000 the PX4
# reading (main mode in bits 16-23) finds no mode either. Not 0: CURRENT_MODE's
# intended_custom_mode says "unknown" with 0.
RPS_MODES = {0x100: "HOLD", 0x101: "REMOTE", 0x102: "FAILSAFE"}

# ArduPlane/mode.h, Mode::Number
PLANE_MODES = {0: "MANUAL", 1: "CIRCLE", 2: "STABILIZE", 3: "TRAINING", 4: "ACRO", 5: "FBWA", 6: "FBWB",
               7: "CRUISE", 8: "AUTOTUNE", 10: "AUTO", 11: "RTL", 12: "LOITER", 13: "TAKEOFF", 14: "AVOID_ADSB",
               15: "GUIDED", 16: "INITIALISING", 17: "QSTABILIZE", 18: "QHOVER", 19: "QLOITER", 20: "QLAND",
               21: "QRTL", 22: "QAUTOTUNE", 23: "QACRO", 24: "THERMAL", 25: "LOITER_ALT_QLAND"}

# px4_custom_mode.h: PX4_CUSTOM_MAIN_MODE_* and the AUTO sub modes
PX4_MAIN_MODES = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD", 7: "STABILIZED",
                  8: "RATTITUDE", 9: "SIMPLE", 10: "TERMINATION"}
PX4_AUTO_SUB_MODES = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND", 8: "FOLLOW_TARGET",
                      9: "PRECLAND", 10: "VTOL_TAKEOFF"}


def _px4(custom_mode: int) -> str | None:
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    name = PX4_MAIN_MODES.get(main)
    if name == "AUTO" and sub in PX4_AUTO_SUB_MODES:
        return f"AUTO.{PX4_AUTO_SUB_MODES[sub]}"
    return name


def mode_name(autopilot: int | None, custom_mode: int | None) -> str:
    """``"GUIDED"``, ``"AUTO.LOITER"``, ``"REMOTE"``; ``"mode N"`` for a number the table lacks,
    ``"-"`` before the first heartbeat."""
    if custom_mode is None:
        return "-"
    if autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        name = PLANE_MODES.get(custom_mode)
    elif autopilot == mavlink.MAV_AUTOPILOT_PX4:
        name = _px4(custom_mode)
    else:
        name = RPS_MODES.get(custom_mode)
    return name or f"mode {custom_mode}"
