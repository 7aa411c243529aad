"""Issue 11, item 5: on udpin, a spoofed frame of the followed system from another port does
not take the reply address while the real peer is talking (station and emulator)."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.config.gcs import load_gcs_config
from rps_gcs.connection import parse_connection

ROOT = Path(__file__).resolve().parents[2]
REAL, SPOOF = ("127.0.0.1", 40001), ("127.0.0.1", 40002)


def _frame(sysid: int, compid: int, build) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    return build(mav).pack(mav)


def _vehicle_heartbeat(mav):
    return mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 4)


def test_station_keeps_its_vehicle_address_against_a_spoofed_heartbeat(tmp_path):
    from rps_gcs.process import GcsProcess
    from rps_gcs.shell.transport import PEER_HOLD_S

    t = [0.0]
    cfg = load_gcs_config(ROOT / "configs" / "gcs.toml", [])
    proc = GcsProcess(cfg, parse_connection("udpin:127.0.0.1:0"), tmp_path, viewer="none", clock=lambda: t[0])
    try:
        hb = _frame(1, 1, _vehicle_heartbeat)
        for k in range(10):
            t[0] = 0.1 * k
            proc.on_datagram(hb, REAL)
            proc.on_datagram(hb, SPOOF)  # the attacker's copy, sysid 1, another port
        assert proc.transport.peer == REAL and proc.transport.peer_changes_refused == 10
        assert len([e for e in proc.outputs.events if "spoofed" in e["text"]]) == 1  # coalesced
        t[0] = 0.9 + PEER_HOLD_S + 0.1  # the vehicle went quiet (restarted on a new port): follow it
        proc.on_datagram(hb, SPOOF)
        assert proc.transport.peer == SPOOF
    finally:
        proc.outputs.display.close()


def test_emulator_keeps_its_station_address_against_a_spoofed_frame():
    from rps_vehicle_emu.emu.config import load_emu_config
    from rps_vehicle_emu.emu.personalities import make_emulated_vehicle
    from rps_vehicle_emu.emu.process import EmuProcess
    from rps_vehicle_emu.link.delay import FixedDelay

    cfg = load_emu_config(ROOT / "configs" / "emu.toml", ["uncertainty.enabled=false"])
    core = make_emulated_vehicle(cfg.file, cfg.airframe)
    shell = EmuProcess(core, parse_connection("udpin:127.0.0.1:0"), lambda ch: FixedDelay(0.0), FixedDelay(0.0),
                       clock=lambda: 0.0)
    gcs_hb = _frame(255, 190, lambda m: m.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                                           0, 0, 4))
    for k in range(1, 11):
        shell._on_datagram(bytes(bytearray(gcs_hb)), REAL)  # a socket hands over a new object each time
        shell._on_datagram(bytes(bytearray(gcs_hb)), SPOOF)  # a replayed copy from another port
        shell._step(0.1 * k)
    assert shell._udp_peer == REAL and shell.io["peer_changes_refused"] >= 5
