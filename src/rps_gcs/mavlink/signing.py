"""MAVLink 2 message signing for both processes, pure (docs/real-autopilot.md, "Signing").

The key: a file holding the 32-byte secret raw, or one passphrase line, from which the key is
sha256(passphrase) — what MAVProxy's ``signing setup PASSPHRASE`` does, so the same passphrase
file works for MAVProxy, rps-gcs and rps-emu.

pymavlink does the cryptography (``MAVLink.signing``: ``secret_key``, ``sign_outgoing``,
``allow_unsigned_callback``; ``check_signature`` rejects a timestamp that does not increase per
(link_id, sysid, compid) stream and a new stream more than 60 s behind). A rejected frame comes
out of ``parse_buffer`` as BAD_DATA "Invalid signature"; ``classify_rejected`` tells the three
reasons apart so they can be counted: unsigned, bad signature (forged or wrong key), replay
(a correct signature with an old timestamp).

Timestamps are in 10 us units since 2015-01-01 00:00:00 UTC. pymavlink only adds 1 per signed
frame it sends, so the owner calls ``refresh`` with the wall clock before sending: an idle or
slow stream would otherwise fall behind the clock and a peer that restarts would refuse it.
"""

from __future__ import annotations

import hashlib
import json
import struct
import types
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

EPOCH_2015_UNIX_S = 1420070400.0
KEY_LEN = 32
SIGNATURE_LEN = 13  # link_id (1) + timestamp (6) + signature (6)
# unsigned messages accepted even with signing on (ArduPilot accepts RADIO_STATUS everywhere:
# libraries/GCS_MAVLink/GCS_Signing.cpp, accept_unsigned_callback)
UNSIGNED_ALLOWED = frozenset({mavlink.MAVLINK_MSG_ID_RADIO_STATUS})


class SigningKeyError(ValueError):
    """The signing key file is missing, empty or not usable; the message names the file and why.

    A ValueError, so a caller that reports bad arguments catches it with them; named for what it
    is, not after the builtin KeyError (a missing mapping key), which it has nothing to do with."""


# a raw key with fewer distinct bytes than this is a pattern, not a secret (all zeros, one byte
# repeated, "abab..."); 32 random bytes have about 31 distinct values, fewer than 8 has odds < 1e-20
MIN_DISTINCT_KEY_BYTES = 8


def key_file_problem(mode: int) -> str | None:
    """Why a key file with permission bits ``mode`` must not be used (ssh's rule), or None."""
    if mode & 0o077:
        return (f"permissions {mode & 0o777:04o} let group or others read or write the signing key; "
                f"run: chmod 600 FILE")
    return None


def weak_key_problem(key: bytes) -> str | None:
    """Why 32 raw key bytes are no secret, or None."""
    if not any(key):
        return "all-zero key: that is no key at all; make one with: head -c 32 /dev/urandom > FILE"
    if len(set(key)) < MIN_DISTINCT_KEY_BYTES:
        return (f"trivially low-entropy key ({len(set(key))} distinct byte values in {len(key)}); "
                f"make one with: head -c 32 /dev/urandom > FILE")
    return None


def load_key(path: str | Path) -> bytes:
    """32 raw bytes as they are, otherwise the first line as a passphrase -> sha256. Refuses a
    file group or others may read or write, and a raw key that is a pattern (issue 28)."""
    p = Path(path)
    try:
        data = p.read_bytes()
        mode = p.stat().st_mode
    except OSError as exc:
        raise SigningKeyError(f"{p}: cannot read the signing key: {exc.strerror or exc}") from None
    why = key_file_problem(mode)
    if why:
        raise SigningKeyError(f"{p}: {why.replace('FILE', str(p))}")
    if len(data) == KEY_LEN:
        why = weak_key_problem(data)
        if why:
            raise SigningKeyError(f"{p}: {why.replace('FILE', str(p))}")
        return data
    try:
        lines = data.decode("utf-8", "strict").splitlines() if data else []
    except UnicodeDecodeError:
        raise SigningKeyError(f"{p}: neither 32 raw key bytes ({len(data)} bytes) "
                              "nor a UTF-8 passphrase line") from None
    phrase = lines[0].strip() if lines else ""
    if not phrase:
        raise SigningKeyError(f"{p}: empty: expected 32 raw key bytes or a passphrase line")
    return hashlib.sha256(phrase.encode("utf-8")).digest()


def timestamp_10us(unix_s: float) -> int:
    return max(int((unix_s - EPOCH_2015_UNIX_S) * 1e5), 0)


@dataclass
class SigningCounters:
    accepted_signed: int = 0  # frames whose signature checked out
    rejected_unsigned: int = 0
    rejected_bad_signature: int = 0
    rejected_replay: int = 0

    def as_dict(self) -> dict:
        return dict(vars(self))


def enable(mav: mavlink.MAVLink, key: bytes, unix_s: float, link_id: int = 0, sign_outgoing: bool = True,
           allow_unsigned=UNSIGNED_ALLOWED) -> None:
    """Sign what ``mav`` sends and verify what it parses (one object may do either or both)."""
    if len(key) != KEY_LEN:
        raise ValueError(f"key: must be {KEY_LEN} bytes, got {len(key)}")
    s = mav.signing
    s.secret_key = bytes(key)
    s.link_id = link_id & 0xFF
    s.sign_outgoing = sign_outgoing
    s.timestamp = timestamp_10us(unix_s)
    s.allow_unsigned_callback = lambda _mav, msg_id: msg_id in allow_unsigned
    mav.check_signature = types.MethodType(_check_signature, mav)


def _check_signature(self: mavlink.MAVLink, msgbuf: bytearray, src_system: int, src_component: int) -> bool:
    """pymavlink's check, reordered: the signature first, then the timestamp. pymavlink 2.4.50
    records a stream's timestamp before it looks at the signature, so one forged frame with a
    far-future timestamp would make every genuine frame after it look like a replay."""
    h = hashlib.sha256()
    h.update(self.signing.secret_key)
    h.update(msgbuf[:-6])
    if h.digest()[:6] != bytes(msgbuf[-6:]):
        return False
    link_id = msgbuf[-13]
    lo, hi = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
    timestamp = lo + (hi << 32)
    key = (link_id, src_system, src_component)
    last = self.signing.stream_timestamps.get(key)
    if last is not None and timestamp <= last:
        return False  # replayed (or reordered) frame
    if last is None and timestamp + 6_000_000 < self.signing.timestamp:
        return False  # a new stream more than 60 s behind our clock
    self.signing.stream_timestamps[key] = timestamp
    self.signing.timestamp = max(self.signing.timestamp, timestamp)
    return True


def refresh(mav: mavlink.MAVLink, unix_s: float) -> None:
    """Keep the outgoing timestamp at least the wall clock (it never goes back)."""
    if mav.signing.secret_key is not None:
        mav.signing.timestamp = max(mav.signing.timestamp, timestamp_10us(unix_s))


def is_signature_rejection(m) -> bool:
    return m.get_type() == "BAD_DATA" and "signature" in str(getattr(m, "reason", "")).lower()


def classify_rejected(frame: bytes, key: bytes) -> str:
    """Why a frame pymavlink refused was refused: "unsigned", "bad_signature" or "replay"."""
    if len(frame) < 10 or frame[0] != mavlink.PROTOCOL_MARKER_V2 or not frame[2] & mavlink.MAVLINK_IFLAG_SIGNED:
        return "unsigned"
    if len(frame) < 12 + SIGNATURE_LEN:
        return "bad_signature"
    h = hashlib.sha256()
    h.update(key)
    h.update(bytes(frame[:-6]))
    return "replay" if h.digest()[:6] == bytes(frame[-6:]) else "bad_signature"


def count_rejection(counters: SigningCounters, frame: bytes, key: bytes) -> str:
    why = classify_rejected(frame, key)
    setattr(counters, f"rejected_{why}", getattr(counters, f"rejected_{why}") + 1)
    return why


def signed_timestamp(frame: bytes) -> int | None:
    """The 10 us timestamp of a signed MAVLink 2 frame (for tests and logs)."""
    if len(frame) < 12 + SIGNATURE_LEN or not frame[2] & mavlink.MAVLINK_IFLAG_SIGNED:
        return None
    lo, hi = struct.unpack("<IH", bytes(frame[-12:-6]))
    return lo + (hi << 32)


def save_streams(path: str | Path, streams: dict[tuple[int, int, int], int]) -> None:
    """Write the replay table ((link_id, sysid, compid) -> last timestamp) atomically, so a
    restarted process refuses what it accepted before (MAVLink's signing spec: keep the
    timestamp across restarts). Raises OSError."""
    from rps_gcs.safe_files import write_atomic  # a fresh temporary, never a planted symlink

    write_atomic(path, json.dumps({"streams": [[*k, v] for k, v in sorted(streams.items())]}) + "\n")


def load_streams(path: str | Path) -> dict[tuple[int, int, int], int]:
    """The replay table saved by ``save_streams``; empty when there is none yet. ValueError
    when the file is not one."""
    try:
        data = json.loads(Path(path).read_text())
        return {(int(a), int(b), int(c)): int(ts) for a, b, c, ts in data["streams"]}
    except FileNotFoundError:
        return {}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a signing state file: {exc}") from None
