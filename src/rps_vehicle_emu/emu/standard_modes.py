"""The rps personality's modes by MAVLink's standard modes protocol (mavlink.io, "Standard Modes
Protocol"): AVAILABLE_MODES names each custom mode, CURRENT_MODE says which one is active, so a
ground station that knows nothing of this autopilot (QGroundControl's generic firmware plugin)
can show HOLD / REMOTE / FAILSAFE instead of "Custom:0x101". Pure: it builds messages.

pymavlink 2.4.50 has these messages in its development dialect only (MAVLink later moved them
to common); the frames are the same (CRC extra 134 and 193 as in common.xml), packed by the
wire's common encoder. A receiver on the common dialect counts them as unknown and drops them.
"""

from __future__ import annotations

import math
from typing import Callable

from pymavlink.dialects.v20 import development

from rps_vehicle_emu.emu.modes import Mode

# Every 2 s (the protocol's nominal 0.5 Hz), and at once on every mode change.
CURRENT_MODE_INTERVAL_S = 2.0
# None of the three is a MAVLink standard mode (HOLD and FAILSAFE hold 1 g, not an altitude, a
# position or a course), and none is selected by a command: HOLD is the boot mode, REMOTE is what
# the station's stream of commands makes, FAILSAFE what their absence makes.
PROPERTIES = development.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
MODES = (Mode.HOLD, Mode.REMOTE, Mode.FAILSAFE)  # AVAILABLE_MODES.mode_index 1, 2, 3


def available_modes(index: int) -> list | None:
    """AVAILABLE_MODES for MAV_CMD_REQUEST_MESSAGE param2 = ``index``: 0 all of them, 1..3 the
    one of that index; None for any other index."""
    if index == 0:
        picked = list(enumerate(MODES, start=1))
    elif 1 <= index <= len(MODES):
        picked = [(index, MODES[index - 1])]
    else:
        return None
    return [development.MAVLink_available_modes_message(len(MODES), i, development.MAV_STANDARD_MODE_NON_STANDARD,
                                                        int(mode), PROPERTIES, mode.name.encode())
            for i, mode in picked]


def intended_mode(mode: Mode) -> int:
    """CURRENT_MODE.intended_custom_mode: REMOTE once the station has commanded (also while the
    failsafe holds: the protocol's "left that mode due to a failsafe"); 0 (unknown) before."""
    return 0 if mode is Mode.HOLD else int(Mode.REMOTE)


def current_mode(mode: Mode):
    return development.MAVLink_current_mode_message(development.MAV_STANDARD_MODE_NON_STANDARD, int(mode),
                                                    intended_mode(mode))


class CurrentModeSchedule:
    """When CURRENT_MODE is next due on the vehicle clock: ``CURRENT_MODE_INTERVAL_S`` after the
    last one sent (a mode change sends one at once, so it restarts the interval)."""

    def __init__(self):
        self.next_s = 0.0

    def due(self, t_s: float) -> bool:
        return t_s + 1e-9 >= self.next_s

    def sent(self, t_s: float) -> None:
        self.next_s = t_s + CURRENT_MODE_INTERVAL_S


def requested(msg_id: int, param2: float, mode: Mode, send: Callable[[object], None]) -> int | None:
    """MAV_CMD_REQUEST_MESSAGE of AVAILABLE_MODES (param2: the index, 0 all) or CURRENT_MODE:
    ``send`` each message, return the MAV_RESULT (a bad index: DENIED, nothing sent); None for
    another message."""
    if msg_id == development.MAVLINK_MSG_ID_CURRENT_MODE:
        msgs: list | None = [current_mode(mode)]
    elif msg_id == development.MAVLINK_MSG_ID_AVAILABLE_MODES:
        msgs = available_modes(int(param2) if math.isfinite(param2) and param2 == int(param2) else -1)
    else:
        return None
    for msg in msgs or []:
        send(msg)
    return development.MAV_RESULT_DENIED if msgs is None else development.MAV_RESULT_ACCEPTED
