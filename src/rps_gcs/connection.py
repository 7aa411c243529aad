"""Connection strings in pymavlink / MAVProxy style, parsed (pure)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class Endpoint:
    kind: Literal["udpin", "udpout", "tcp", "tcpin", "serial"]
    host: str  # for serial: the device path
    port: int  # for serial: the baud rate


def parse_connection(text: str) -> Endpoint:
    """``udpin:HOST:PORT`` (bind; reply to the followed vehicle's address), ``udpout:HOST:PORT`` (send there),
    ``tcp:HOST:PORT`` (connect), ``tcpin:HOST:PORT`` (listen), ``/dev/ttyX:BAUD`` or
    ``serial:/dev/ttyX:BAUD`` (a serial device, 57600 baud when BAUD is left out)."""
    body = text.strip()
    if body.startswith("serial:"):
        body = body[len("serial:"):]
    if body.startswith("/dev/") or body.upper().startswith("COM"):
        dev, sep, baud = body.rpartition(":")
        if not sep:
            dev, baud = body, "57600"
        if not baud.isdigit() or int(baud) <= 0:
            raise ValueError(f"connection {text!r}: baud rate {baud!r} is not a positive number")
        return Endpoint("serial", dev, int(baud))
    parts = text.strip().split(":")
    if len(parts) != 3 or parts[0] not in ("udpin", "udpout", "tcp", "tcpin", "udp"):
        raise ValueError(f"connection {text!r}: expected udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
                         "tcpin:HOST:PORT or /dev/ttyX:BAUD")
    kind = "udpin" if parts[0] == "udp" else parts[0]
    try:
        port = int(parts[2])
    except ValueError:
        raise ValueError(f"connection {text!r}: port {parts[2]!r} is not a number") from None
    if not 0 <= port <= 65535:
        raise ValueError(f"connection {text!r}: port {port} out of range")
    return Endpoint(kind, parts[1] or "127.0.0.1", port)
