"""The emulator's serial device (rps_vehicle_emu.emu.serial_port) on a pseudo-terminal of this
machine: bytes in as a stream, frames out whole or not at all, a full port counted, never blocking."""

from __future__ import annotations

import asyncio
import importlib.util
import os
import termios
import tty

import pytest

from rps_vehicle_emu.emu.process import EmuProcess, parse_endpoint
from rps_vehicle_emu.emu.serial_port import WRITE_BUFFER_BYTES, SerialPort

pytestmark = pytest.mark.skipif(importlib.util.find_spec("serial") is None, reason="needs pyserial")
FRAME = 100


def _frame(i: int) -> bytes:
    return i.to_bytes(4, "big") + bytes([i % 251 + 1]) * (FRAME - 4)


def test_the_emulator_takes_a_serial_device_in_the_grammar_of_every_rps_tool():
    ep = parse_endpoint("/dev/ttyUSB0:57600")
    assert (ep.kind, ep.host, ep.port) == ("serial", "/dev/ttyUSB0", 57600) and str(ep) == "/dev/ttyUSB0:57600"
    assert parse_endpoint("serial:/tmp/radio:115200").host == "/tmp/radio"
    with pytest.raises(ValueError, match="second station"):
        EmuProcess(None, ep, lambda ch: None, None, also_to=(parse_endpoint("udpout:127.0.0.1:14550"),))


def test_a_port_that_is_not_read_drops_whole_frames_and_the_rest_arrive_in_order():
    master, slave = os.openpty()
    tty.setraw(master, termios.TCSANOW)
    name = os.ttyname(slave)
    io = {"tx_datagrams": 0, "tx_no_peer": 0, "tx_errors": 0}
    received: list[bytes] = []

    async def run() -> bytes:
        port = SerialPort(name, 57600, received.append, io).open(asyncio.get_running_loop())
        sent = 0
        for i in range(20_000):  # until the pty's buffer and ours are full (bounded)
            port.write(_frame(i))
            sent += 1
            if io["tx_dropped_serial"] >= 10:
                break
        assert len(port._pending) <= WRITE_BUFFER_BYTES
        os.write(master, b"\xfd uplink bytes")
        out = bytearray()
        os.set_blocking(master, False)
        for _ in range(2000):  # drain the port (bounded), letting the loop write what waits
            await asyncio.sleep(0.001)
            try:
                out += os.read(master, 65536)
            except BlockingIOError:
                if not port._pending and received:
                    break
        port.close()
        return bytes(out), sent

    try:
        out, sent = asyncio.run(run())
    finally:
        os.close(master)
        os.close(slave)
    assert io["tx_dropped_serial"] >= 10 and io["tx_dropped_serial_bytes"] == FRAME * io["tx_dropped_serial"]
    assert len(out) % FRAME == 0  # never half a frame
    ids = [int.from_bytes(out[k:k + 4], "big") for k in range(0, len(out), FRAME)]
    assert ids == sorted(ids) and all(out[k:k + FRAME] == _frame(i) for k, i in zip(range(0, len(out), FRAME), ids))
    assert len(ids) + io["tx_dropped_serial"] == sent and io["tx_datagrams"] == len(ids)
    assert b"".join(received) == b"\xfd uplink bytes"


def test_a_missing_device_is_an_oserror_naming_why():
    with pytest.raises(OSError) as exc:
        asyncio.run(_open("/dev/ttyUSB_rps_none"))
    assert "No such file" in str(exc.value) or exc.value.errno == 2


async def _open(device: str) -> None:
    SerialPort(device, 57600, lambda data: None, {}).open(asyncio.get_running_loop())
