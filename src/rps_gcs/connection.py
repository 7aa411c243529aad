"""Connection strings in pymavlink / MAVProxy style, parsed (pure): the one grammar of every rps tool.

    udpin:HOST:PORT    bind HOST:PORT, reply to whoever the tool follows (0.0.0.0 = every interface)
    udpout:HOST:PORT   send to HOST:PORT from an ephemeral port, take replies there
    udp:HOST:PORT      the option's own direction, as in MAVProxy (``--master udp:`` binds,
                       ``--out udp:`` sends): udpin for an option that listens (rps-gcs --connect,
                       rps-netem --listen), udpout for one that names a peer (rps-emu --gcs,
                       rps-netem --forward); the same string therefore joins the two ends
    tcp:HOST:PORT      connect (and retry)
    tcpin:HOST:PORT    listen
    /dev/ttyX[:BAUD], COMn[:BAUD], serial:PATH[:BAUD]   a serial device (57600 baud by default;
                       serial: takes any path, e.g. a link socat made to a pseudo-terminal)

Each option says which kinds it takes; an error names the option, the string and the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Kind = Literal["udpin", "udpout", "tcp", "tcpin", "serial"]
ALL_KINDS: tuple[str, ...] = ("udpin", "udpout", "tcp", "tcpin", "serial")
_FORMS = {"udpin": "udpin:HOST:PORT", "udpout": "udpout:HOST:PORT", "tcp": "tcp:HOST:PORT",
          "tcpin": "tcpin:HOST:PORT", "serial": "/dev/ttyX:BAUD"}


@dataclass(frozen=True)
class Endpoint:
    kind: Kind
    host: str  # for serial: the device path
    port: int  # for serial: the baud rate

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"{self.host}:{self.port}"
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.kind}:{host}:{self.port}"


def _forms(allowed: tuple[str, ...]) -> str:
    return ", ".join(_FORMS[k] for k in allowed)


def _serial(text: str, body: str, where: str) -> Endpoint:
    dev, sep, baud = body.rpartition(":")
    if not sep:
        dev, baud = body, "57600"
    if not baud.isdigit() or int(baud) <= 0:
        raise ValueError(f"{where}: baud rate {baud!r} is not a positive number")
    return Endpoint("serial", dev, int(baud))


def _network(text: str, kind: str, rest: str, where: str) -> Endpoint:
    host, sep, port_text = rest.rpartition(":")
    if not sep:
        raise ValueError(f"{where}: expected {kind}:HOST:PORT")
    host = host.strip("[]") or "127.0.0.1"
    try:
        port = int(port_text, 10)
    except ValueError:
        raise ValueError(f"{where}: port {port_text!r} is not a number") from None
    if not 0 <= port <= 65535:
        raise ValueError(f"{where}: port {port} out of range [0, 65535]")
    if port == 0 and kind in ("udpout", "tcp"):
        raise ValueError(f"{where}: port 0 cannot be sent to")
    return Endpoint(kind, host, port)  # type: ignore[arg-type]


def parse_connection(text: str, option: str = "connection", allowed: tuple[str, ...] = ALL_KINDS,
                     udp_means: str = "udpin") -> Endpoint:
    """Parse ``text`` for ``option`` (named in the error), taking only the ``allowed`` kinds;
    ``udp:`` is read as ``udp_means`` (the option's direction, see the module docstring).
    Raises ValueError with one line naming the option, the string and the reason."""
    where = f"{option} {text!r}"
    body = text.strip()
    if body.startswith("serial:"):  # any path: a socat pty's link, a device outside /dev
        ep = _serial(text, body[len("serial:"):], where)
    elif body.startswith("/dev/") or body.upper().startswith("COM"):
        ep = _serial(text, body, where)
    else:
        kind, sep, rest = body.partition(":")
        if not sep or kind not in ALL_KINDS + ("udp",):
            raise ValueError(f"{where}: expected {_forms(allowed)}")
        ep = _network(text, udp_means if kind == "udp" else kind, rest, where)
    if ep.kind not in allowed:
        raise ValueError(f"{where}: {ep.kind} is not taken here; expected {_forms(allowed)}")
    return ep
