"""Seeded generators of bad MAVLink input: random bytes and mutations of valid frames.

Pure (an injected ``random.Random``), shared by the property tests, the live bad-bytes test
and bench/reliability_figures.py. Every datagram is tagged with the mutation that made it,
so a test can count what it sent.

Valid frames that pass the CRC are only ever generated from systems neither process obeys
(sysid 7 and 200) or with content both must ignore, so a *correct* receiver's flight is
unaffected by anything produced here; a frame a receiver acts on would be a test bug.
"""

from __future__ import annotations

import os
import random
import struct

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v10 import common as mav1
from pymavlink.dialects.v20 import common as mav2

STRANGERS = (7, 200)  # sysids neither the station (follows 1) nor the vehicle (obeys 255) acts on
KINDS = ("random", "bitflip", "truncated", "bad_crc", "bad_length", "unknown_id", "oversized", "mixed_v1_v2",
         "stranger_valid", "empty")
# ids that no common.xml message uses (so pymavlink cannot check their CRC)
UNKNOWN_IDS = (2, 3, 5, 9, 13, 17, 25, 43, 52, 56, 57, 58, 59, 60, 71, 72, 78, 79, 80, 94, 95, 96, 97, 98, 99,
               150, 160, 180, 199, 201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 300, 999, 4000, 60000,
               0xFFFFFF)


class _Capture:
    def __init__(self):
        self.frames: list[bytes] = []

    def write(self, buf: bytes) -> None:
        self.frames.append(bytes(buf))


def valid_frames(sysid: int, compid: int = 1) -> list[bytes]:
    """One frame of each message the two processes exchange, MAVLink 2 and MAVLink 1,
    sent by ``sysid``; used as the seeds that the mutations start from."""
    out = []
    for dialect in (mav2, mav1):
        cap = _Capture()
        m = dialect.MAVLink(cap, sysid, compid)
        m.send(m.heartbeat_encode(1, 0, 153, 1, 4))
        m.send(m.set_attitude_target_encode(1000, 1, 1, 197, [1, 0, 0, 0], 0.0, 0.05, 0.0, 0.0))
        m.send(m.named_value_float_encode(1000, b"NYC", 2.0))
        m.send(m.timesync_encode(0, 123456789))
        m.send(m.timesync_encode(987654321, 123456789))
        m.send(m.command_long_encode(1, 1, 511, 0, 32, 20000, 0, 0, 0, 0, 0))
        m.send(m.param_set_encode(1, 1, b"FS_TIMEOUT_S", 0.2, 9))
        m.send(m.param_request_list_encode(1, 1))
        m.send(m.local_position_ned_encode(1000, 1.0, 0.0, -2.0, 246.0, 0.0, -30.0))
        m.send(m.highres_imu_encode(1000000, 0.2, 0.0, -19.6, 0, 0.1, 0, 0, 0, 0, 350, 1, 8000, 240, 0x1E3F))
        m.send(m.attitude_encode(1000, 0.0, 0.1, 0.0, 0.0, 0.1, 0.0))
        m.send(m.vfr_hud_encode(246, 246, 0, 80, 8000, 30))
        m.send(m.statustext_encode(4, b"failsafe: spoofed by a stranger"))
        m.send(m.manual_control_encode(1, -800, 0, 500, 0, 0))
        m.send(m.command_ack_encode(511, 0))
        out += cap.frames
    return out


def _flip(rng: random.Random, data: bytes, n: int, lo: int = 0) -> bytes:
    """``n`` distinct bits flipped at or after byte ``lo`` (two flips of one bit would cancel)."""
    b = bytearray(data)
    for bit in rng.sample(range(8 * lo, 8 * len(b)), n):
        b[bit // 8] ^= 1 << (bit % 8)
    return bytes(b)


def _payload_start(frame: bytes) -> int:
    return 10 if frame[0] == 0xFD else 6


def _damage(rng: random.Random, frame: bytes) -> bytes:
    """One flipped bit in the payload or CRC: the length is intact, so the CRC must catch it."""
    return _flip(rng, frame, 1, _payload_start(frame))


def mutate(rng: random.Random, kind: str, seeds: list[bytes], strangers: list[bytes]) -> bytes:
    f = rng.choice(seeds)
    if kind == "random":
        n = rng.choice((1, 2, 8, 12, 20, 64, 280, rng.randrange(0, 600)))
        head = rng.choice((b"", b"\xfd", b"\xfe"))  # often start like a frame
        return head + rng.randbytes(n)
    if kind == "bitflip":  # 1-3 bits anywhere, header included (CRC-16/X.25 catches them all in payload)
        return _flip(rng, f, rng.randint(1, 3))
    if kind == "truncated":
        return f[:rng.randrange(1, len(f))]
    if kind == "bad_crc":
        b = bytearray(f)
        crc_at = len(b) - 2
        b[crc_at:crc_at + 2] = struct.pack("<H", (struct.unpack("<H", bytes(b[crc_at:crc_at + 2]))[0]
                                                  ^ rng.randrange(1, 65536)))
        return bytes(b)
    if kind == "bad_length":
        b = bytearray(f)
        b[1] = (b[1] + rng.randrange(1, 256)) & 0xFF
        return bytes(b)
    if kind == "unknown_id":
        b = bytearray(f)
        mid = rng.choice(UNKNOWN_IDS)
        if b[0] == 0xFD:
            b[7:10] = mid.to_bytes(3, "little")
        else:
            b[5] = mid & 0xFF if mid < 256 else 2
        return bytes(b)
    if kind == "oversized":  # a frame buried in a datagram far bigger than any MAVLink frame
        pad = rng.randbytes(rng.randrange(300, 2000))
        f = _damage(rng, f) if rng.random() < 0.5 else rng.choice(strangers)
        return f + pad if rng.random() < 0.5 else pad + f
    if kind == "mixed_v1_v2":  # frames of both versions in one datagram: the peer's damaged, strangers' intact
        parts = [_damage(rng, rng.choice(seeds)) if rng.random() < 0.5 else rng.choice(strangers)
                 for _ in range(rng.randint(2, 6))]
        return b"".join(parts)
    if kind == "stranger_valid":  # good CRC, from a system nobody obeys
        return rng.choice(strangers)
    if kind == "empty":
        return b""
    raise ValueError(f"kind: unknown mutation {kind!r}")


# messages a receiver answers or obeys from any system by design (docs/protocol.md: commands
# are accepted from anyone; a refused PARAM_SET and any TIMESYNC request are answered): a stranger's intact copy is not
# "bad bytes" and is left out here (docs/reliability.md, finding 3)
ANSWERED = {76, 23, 21, 111}  # COMMAND_LONG, PARAM_SET, PARAM_REQUEST_LIST, TIMESYNC


def _msgid(frame: bytes) -> int:
    return int.from_bytes(frame[7:10], "little") if frame[0] == 0xFD else frame[5]


def bad_datagrams(n: int, seed: int, peer_sysid: int) -> list[tuple[str, bytes]]:
    """``n`` (kind, datagram) pairs. ``peer_sysid``: the system the receiver listens to (its
    frames are the mutation seeds, so damaged copies look like its own traffic)."""
    rng = random.Random(seed)
    seeds = valid_frames(peer_sysid)
    strangers = [fr for s in STRANGERS for fr in valid_frames(s) if _msgid(fr) not in ANSWERED]
    out = []
    for _ in range(n):
        kind = rng.choice(KINDS)
        out.append((kind, mutate(rng, kind, seeds, strangers)))
    return out
