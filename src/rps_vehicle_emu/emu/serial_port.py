"""The emulator's serial device (``rps-emu --gcs /dev/ttyUSB0:57600``): a thin shell over pyserial.

pyserial opens the device and sets its baud rate and raw mode (pip install pyserial: only a
serial run needs it). What arrives is handed on as a byte stream (the ``"serial"`` channel: a
frame may span two reads). Writes never block the plant loop: what the port's buffer does not
take now waits in a buffer of at most ``WRITE_BUFFER_BYTES``, written when the port is writable;
a frame that would overflow it is dropped whole and counted (``io["tx_dropped_serial"]``,
``io["tx_dropped_serial_bytes"]``), as an autopilot skips a message its port has no room for. A
radio that stopped taking bytes therefore never grows the emulator's memory, and never receives
seconds-old telemetry when it resumes. The radio's own rate and buffer are the downlink link
model's (``--downlink "rate 46kbit limit 64"``: docs/serial.md), applied before these bytes.
"""

from __future__ import annotations

import os
from typing import Callable

SERIAL = "serial"  # the uplink channel of a serial device
WRITE_BUFFER_BYTES = 4096  # about 0.7 s of a 57 600 baud port
READ_BYTES = 4096


class SerialPort:
    """``on_bytes(data)``: each read; ``io``: the process's counters (tx_datagrams counts frames out)."""

    def __init__(self, device: str, baud: int, on_bytes: Callable[[bytes], None], io: dict[str, int]):
        self.device, self.baud = device, baud
        self.on_bytes = on_bytes
        self.io = io
        for key in ("tx_dropped_serial", "tx_dropped_serial_bytes", "rx_serial_errors"):
            io.setdefault(key, 0)
        self.port = None
        self._loop = None
        self._pending = bytearray()

    def open(self, loop) -> "SerialPort":
        """Open the device (OSError, e.g. no such device, permission denied, goes to the caller)."""
        try:
            import serial  # pyserial
        except ImportError:
            raise OSError("pyserial is not installed (pip install pyserial)") from None
        try:
            self.port = serial.Serial(self.device, self.baud, timeout=0, write_timeout=0)
        except serial.SerialException as exc:  # pyserial's: an OSError with the errno lost
            raise OSError(exc.errno, exc.strerror or str(exc)) from None
        self._loop = loop
        loop.add_reader(self.port.fileno(), self._readable)
        return self

    def _readable(self) -> None:
        try:
            data = self.port.read(READ_BYTES)
        except OSError:  # the device went away (a USB adapter pulled): stop reading, keep flying
            self.io["rx_serial_errors"] += 1
            self._loop.remove_reader(self.port.fileno())
            return
        if data:
            self.on_bytes(data)

    def write(self, frame: bytes) -> None:
        if self.port is None:
            self.io["tx_no_peer"] += 1
            return
        if self._pending:
            if len(self._pending) + len(frame) > WRITE_BUFFER_BYTES:
                self.io["tx_dropped_serial"] += 1
                self.io["tx_dropped_serial_bytes"] += len(frame)
                return
            self._pending += frame
        else:
            rest = self._write_now(frame)
            if rest:
                self._pending += rest
                self._loop.add_writer(self.port.fileno(), self._writable)
        self.io["tx_datagrams"] += 1

    def _write_now(self, data: bytes | bytearray) -> bytes:
        """Write what the port takes now (os.write on pyserial's non-blocking descriptor: its own
        write() spins while the buffer is full); returns the rest."""
        try:
            n = os.write(self.port.fileno(), data)
        except BlockingIOError:
            n = 0
        except OSError:
            self.io["tx_errors"] += 1
            return b""
        return bytes(data[n:])

    def _writable(self) -> None:
        rest = self._write_now(self._pending)
        self._pending = bytearray(rest)
        if not rest:
            self._loop.remove_writer(self.port.fileno())

    def close(self) -> None:
        if self.port is not None:
            self._loop.remove_reader(self.port.fileno())
            if self._pending:
                self._loop.remove_writer(self.port.fileno())
            self.port.close()
            self.port = None
