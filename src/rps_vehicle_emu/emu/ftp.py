"""MAVLink FTP (FILE_TRANSFER_PROTOCOL), which the emulator does not offer: every request is
answered at once with a NAK, error UnknownCommand (mavlink.io, "File Transfer Protocol": the
server answers each request with an ACK or a NAK). AUTOPILOT_VERSION has no
MAV_PROTOCOL_CAPABILITY_FTP either, but a client that tries FTP without asking (MAVProxy's param
module fetches @PARAM/param.pck first) would otherwise retry into a time-out before it falls
back to PARAM_REQUEST_LIST. Pure: a request in, the NAK onto the (sans-I/O) wire.
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mavlink

from rps_vehicle_emu.emu.counters import Counters
from rps_vehicle_emu.emu.wire import Wire

# the payload header: seq_number, session, opcode, size, req_opcode, burst_complete, padding, offset
HEADER = struct.Struct("<HBBBBBBI")
PAYLOAD_LEN = 251  # FILE_TRANSFER_PROTOCOL.payload


def nak_payload(request: list[int] | bytes) -> list[int] | None:
    """The NAK for the request in ``request`` (FILE_TRANSFER_PROTOCOL.payload): its session, its
    sequence number + 1, its opcode as req_opcode, one data byte MAV_FTP_ERR_UNKNOWNCOMMAND.
    None when the payload is itself a reply (ACK or NAK: answering one could loop two servers
    on a router) or shorter than the header."""
    raw = bytes(request)
    if len(raw) < HEADER.size:
        return None
    seq, session, opcode = HEADER.unpack_from(raw)[:3]
    if opcode >= mavlink.MAV_FTP_OPCODE_ACK:
        return None
    head = HEADER.pack((seq + 1) % 65536, session, mavlink.MAV_FTP_OPCODE_NAK, 1, opcode, 0, 0, 0)
    body = head + bytes([mavlink.MAV_FTP_ERR_UNKNOWNCOMMAND])
    return list(body) + [0] * (PAYLOAD_LEN - len(body))


def refuse(m, wire: Wire, counters: Counters) -> None:
    """Answer FILE_TRANSFER_PROTOCOL ``m`` (addressed to us) with its NAK, to its sender."""
    payload = nak_payload(m.payload)
    if payload is None:
        counters.rx_unknown += 1  # a reply (or a stub): no server here answers one
        return
    counters.ftp_refused += 1
    wire.send(wire.tx.file_transfer_protocol_encode(0, m.get_srcSystem(), m.get_srcComponent(), payload))
