"""Issue 11, item 8: queues are bounded in bytes, not only in packets (a flood of 65 kB junk
datagrams behind `delay 1s limit 20000` took the emulator from 85 to 895 MiB)."""

from __future__ import annotations

from pathlib import Path

from pymavlink.dialects.v20 import common as mv

from rps_gcs.connection import parse_connection
from rps_vehicle_emu.emu.config import load_emu_config
from rps_vehicle_emu.emu.personalities import make_emulated_vehicle
from rps_vehicle_emu.emu.process import EmuProcess
from rps_vehicle_emu.link.delay import FixedDelay
from rps_vehicle_emu.link.netem import NetemLink

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "emu.toml"
JUNK = b"\x00" * 65_000
BUDGET = 16 << 20  # the modules' default budgets (literal: the test must run on the old code)


def test_netem_queue_is_bounded_in_bytes_and_drains_to_zero():
    link = NetemLink("delay 1s limit 20000", seed=1)
    for k in range(1000):  # 65 MB offered within 0.1 s
        link.send(k * 1e-4, JUNK)
    held = sum(len(p) for p in (pkt for _, _, pkt in link._heap))
    assert held <= BUDGET and link.dropped_limit > 0
    assert link.queued_bytes == held
    link.poll(5.0)
    assert link.queued_bytes == 0 and len(link) == 0
    link.send(6.0, b"small")  # the budget frees up again
    assert len(link) == 1


def test_emulator_uplink_queue_is_bounded_in_bytes():
    cfg = load_emu_config(CONFIG, ["uncertainty.enabled=false"])
    core = make_emulated_vehicle(cfg.file, cfg.airframe)
    shell = EmuProcess(core, parse_connection("udpin:127.0.0.1:0"), lambda ch: FixedDelay(1.0), FixedDelay(0.0),
                       clock=lambda: 0.0)
    for _ in range(2000):
        shell._on_datagram(JUNK, ("127.0.0.1", 1))
    up = shell.uplinks.models["udp"]
    assert sum(len(p) for _, p in up._queue) <= BUDGET
    assert shell.io["rx_dropped_queue"] > 1000


def test_a_burst_of_due_junk_does_not_stall_the_plant_tick():
    """Live run of issue 11 (bench/hostile_live.py): 16 MiB of 65 kB junk due at once behind
    `delay 1s` was parsed in one plant tick, ~20 ms a datagram: the loop stalled 6.2 s. One
    tick hands the core packets for about 1 ms of wall time (at least one), the rest wait for
    the next ticks and still count against the queue's byte budget."""
    cfg = load_emu_config(CONFIG, ["uncertainty.enabled=false"])
    core = make_emulated_vehicle(cfg.file, cfg.airframe)
    wall = [0.0]
    parsed = []

    def slow_receive(now_s, datagram, channel="udp"):  # a parse that costs 20 ms of wall time
        parsed.append(now_s)
        wall[0] += 0.020

    core.receive = slow_receive
    shell = EmuProcess(core, parse_connection("udpin:127.0.0.1:0"), lambda ch: FixedDelay(1.0), FixedDelay(0.0),
                       clock=lambda: wall[0])
    for _ in range(50):
        shell._on_datagram(JUNK, ("127.0.0.1", 1))
    shell._step(1.5)
    assert len(parsed) == 1  # the old code parsed all 50 (1 s of wall time) in this tick
    assert shell.uplinks.bytes_held["udp"] == 49 * len(JUNK)  # the waiting ones still hold the budget
    for k in range(60):
        shell._step(1.5 + 0.002 * (k + 1))
    assert len(parsed) == 50 and shell.uplinks.bytes_held["udp"] == 0
    assert shell.io["rx_deferred_ticks"] > 0


def _station_command(mav, t_ms: int) -> bytes:
    return mav.set_attitude_target_encode(t_ms, 1, 1, 0b00111000, [1, 0, 0, 0], 0.0, 0.05, 0.0, 0.5).pack(mav)


def _shell_that_knows_its_station(core, clock: list[float]):
    """An emulator shell on ``clock`` whose station (127.0.0.1:40000, sysid 255) has been heard:
    one valid command delivered at t = 1.01 s. Returns (shell, the station's MAVLink, its address,
    a stranger's address)."""
    shell = EmuProcess(core, parse_connection("udpin:127.0.0.1:0"), lambda ch: FixedDelay(1.0), FixedDelay(0.0),
                       clock=lambda: clock[0])
    station, stranger = ("127.0.0.1", 40000), ("127.0.0.1", 40001)
    mav = mv.MAVLink(None, 255, 190)
    shell._on_datagram(_station_command(mav, 0), station)
    clock[0] = 1.01
    shell._step(1.01)  # delivered: its valid frame makes that address the station's
    return shell, mav, station, stranger


def test_a_flood_from_another_address_cannot_crowd_out_the_station_s_commands():
    """Issue 28, item 9: 65 kB junk from another port filled the one uplink queue (16 MiB) the
    station's commands shared; its commands were dropped (`rx_dropped_queue`) and the vehicle's
    1 s command failsafe fired (3 times on a busy machine). Datagrams from the station's address
    (learned from its valid frames) now have a queue of their own; everyone else's share
    another, each with its own budget, both served every tick. (Junk of 2 000 bytes, under the
    size where a stranger's datagram is dropped unread, at 10 000 a second; its parse modelled
    as 0.5 ms of the shell's clock.)"""
    cfg = load_emu_config(CONFIG, ["uncertainty.enabled=false"])
    core = make_emulated_vehicle(cfg.file, cfg.airframe)
    clock = [0.0]
    real_receive = core.receive

    junk = b"\x00" * 2000

    def receive(now_s, datagram, channel="udp"):
        if datagram == junk:
            clock[0] += 0.0005
        else:
            real_receive(now_s, datagram, channel)

    core.receive = receive
    shell, mav, station, stranger = _shell_that_knows_its_station(core, clock)
    sent = 0
    for k in range(1, 151):  # 3 s: the station at 50 Hz, the stranger at 10 000 datagrams/s
        clock[0] = max(clock[0], 1.01 + k * 0.02)
        for _ in range(200):
            shell._on_datagram(junk, stranger)
        shell._on_datagram(_station_command(mav, int(clock[0] * 1000)), station)
        sent += 1
        shell._step(clock[0])
    for k in range(100):
        clock[0] += 0.02
        shell._step(clock[0])
    assert shell.io["rx_dropped_queue"] > 1000  # the junk was dropped at its own budget
    assert core.counters.commands_accepted == 1 + sent, (core.counters.commands_accepted, sent)


def test_a_stranger_s_oversized_datagram_is_dropped_unread_the_station_s_is_not():
    """A 65 kB datagram costs pymavlink ~20 ms to scan; 2 000 a second from another port kept
    the vehicle's loop parsing and the kernel dropped the station's commands at the full
    receive buffer (bench/flood_flight.py, docs/reliability.md). Past 2 KiB a stranger's datagram
    is counted and dropped unread; the station's own address keeps every size."""
    cfg = load_emu_config(CONFIG, ["uncertainty.enabled=false"])
    core = make_emulated_vehicle(cfg.file, cfg.airframe)
    shell, _, station, stranger = _shell_that_knows_its_station(core, [0.0])
    for _ in range(100):
        shell._on_datagram(JUNK, stranger)
    shell._on_datagram(b"\x00" * 2048, stranger)  # at the limit: queued
    shell._on_datagram(JUNK, station)
    assert shell.io["rx_oversized"] == 100
    assert len(shell.uplinks.models["udp-others"]) == 1 and len(shell.uplinks.models["udp"]) == 1
