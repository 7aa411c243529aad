"""The one free-port helper: a port on 127.0.0.1 that nothing holds when asked."""

from __future__ import annotations

import socket

HOST = "127.0.0.1"
KINDS = {"udp": socket.SOCK_DGRAM, "tcp": socket.SOCK_STREAM}


def free_port(kind: str = "udp") -> int:
    """A ``kind`` ("udp" or "tcp") port on 127.0.0.1 the OS just handed out and took back, for a
    process started next to bind. Another process may take it first (rarely: the OS hands ports
    out in turn), so a caller that must know waits for the bind (procs.wait_bound)."""
    with socket.socket(socket.AF_INET, KINDS[kind]) as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]
