"""Connection strings in pymavlink / MAVProxy style, parsed (pure)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class Endpoint:
    kind: Literal["udpin", "udpout", "tcp", "tcpin"]
    host: str
    port: int


def parse_connection(text: str) -> Endpoint:
    """``udpin:HOST:PORT`` (bind, reply to the last sender), ``udpout:HOST:PORT`` (send there),
    ``tcp:HOST:PORT`` (connect), ``tcpin:HOST:PORT`` (listen)."""
    parts = text.strip().split(":")
    if len(parts) != 3 or parts[0] not in ("udpin", "udpout", "tcp", "tcpin", "udp"):
        raise ValueError(f"connection {text!r}: expected udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT "
                         "or tcpin:HOST:PORT")
    kind = "udpin" if parts[0] == "udp" else parts[0]
    try:
        port = int(parts[2])
    except ValueError:
        raise ValueError(f"connection {text!r}: port {parts[2]!r} is not a number") from None
    if not 0 <= port <= 65535:
        raise ValueError(f"connection {text!r}: port {port} out of range")
    return Endpoint(kind, parts[1] or "127.0.0.1", port)
