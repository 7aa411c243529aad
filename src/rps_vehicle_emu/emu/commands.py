"""COMMAND_LONG / COMMAND_INT: the message services every personality shares (set/get a
stream's interval, request one message: a stream's, AUTOPILOT_VERSION, or one the personality
offers besides); any other command goes to the personality. Every command is answered with
COMMAND_ACK, also one whose parameters are NaN, inf or out of range (DENIED by the handler that
checks them, FAILED if a handler raised). The dispatcher has already checked that the command
is addressed to us.
"""

from __future__ import annotations

import math
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from rps_vehicle_emu.emu.streams import STREAMS, StreamSchedule
from rps_vehicle_emu.emu.wire import Wire


class CommandProtocol:
    """``build(msg_id)`` encodes a stream's message now; ``streamable(msg_id)`` says whether
    the personality streams it; ``personality(now_s, m) -> MAV_RESULT`` takes the rest;
    ``requested(msg_id, param2) -> MAV_RESULT | None`` sends a requested message that is no
    stream (None: the personality has no such message)."""

    def __init__(self, wire: Wire, streams: StreamSchedule, build: Callable[[int], object],
                 autopilot_version: Callable[[], object], streamable: Callable[[int], bool],
                 personality: Callable[[float, object], int],
                 requested: Callable[[int, float], int | None] = lambda msg_id, param2: None):
        self.wire = wire
        self.streams = streams
        self.build = build
        self.autopilot_version = autopilot_version
        self.streamable = streamable
        self.personality = personality
        self.requested = requested

    def on_command(self, now_s: float, m) -> None:
        cmd = m.command
        # param1 is a float on the wire: NaN or 1e30 must not raise (int()) or match a stream
        msg_id = int(m.param1) if math.isfinite(m.param1) and 0 <= m.param1 < 2**24 else -1
        if cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self.streams.requested(msg_id, m.param2) if self.streamable(msg_id) \
                else mavlink.MAV_RESULT_UNSUPPORTED
        elif cmd == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
            result = self._get_interval(msg_id)
        elif cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            result = self._request_message(msg_id, m.param2)
        elif cmd == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            result = self._request_message(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0.0)
        else:
            result = self._personality(now_s, m)
        self.wire.send(self.wire.tx.command_ack_encode(cmd, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()))

    def _personality(self, now_s: float, m) -> int:
        """The personality's answer; FAILED if it raised on a parameter it did not foresee: every
        command gets its COMMAND_ACK (issue 28: a NaN DO_SET_MODE used to get none, the
        dispatcher swallowed the ValueError, and a station waiting for the ACK learns nothing)."""
        try:
            return self.personality(now_s, m)
        except (ValueError, OverflowError, TypeError):
            return mavlink.MAV_RESULT_FAILED

    def _get_interval(self, msg_id: int) -> int:
        if msg_id not in STREAMS:
            return mavlink.MAV_RESULT_UNSUPPORTED
        iv = self.streams.interval_s(msg_id)
        self.wire.send(self.wire.tx.message_interval_encode(msg_id, -1 if iv is None else round(iv * 1e6)))
        return mavlink.MAV_RESULT_ACCEPTED

    def _request_message(self, msg_id: int, param2: float) -> int:
        if msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self.wire.send(self.autopilot_version())
        elif msg_id in STREAMS:
            self.wire.send(self.build(msg_id))
        else:
            result = self.requested(msg_id, param2)
            return mavlink.MAV_RESULT_UNSUPPORTED if result is None else result
        return mavlink.MAV_RESULT_ACCEPTED
