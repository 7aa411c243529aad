"""What happened to the emulator's input and output: one record every part counts into."""

from __future__ import annotations

from dataclasses import dataclass, field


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
    ftp_refused: int = 0  # FILE_TRANSFER_PROTOCOL requests answered with a NAK (no FTP here: emu/ftp.py)
    nyc_logged: int = 0  # NAMED_VALUE_FLOAT "NYC" seen (logging only, never flown)
    signing: dict = field(default_factory=dict)  # with a key: accepted_signed, rejected_* by reason

    def reject(self, reason: str) -> None:
        self.commands_rejected[reason] = self.commands_rejected.get(reason, 0) + 1

    def as_dict(self) -> dict:
        d = dict(vars(self))
        d["commands_rejected"] = dict(self.commands_rejected)
        d["signing"] = dict(self.signing)
        return d
