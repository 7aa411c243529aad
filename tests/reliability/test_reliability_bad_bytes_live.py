"""≥ 100 000 bad datagrams into both running processes: no crash, counted, flight unchanged.

A UDP endpoint in ``udpin`` mode replies to the last sender of *any* datagram (docs/protocol.md),
(a stranger's bytes there must not hijack the reply address: tested below). Each process
is therefore fuzzed where it sends to a fixed address: the emulator in ``udpout`` mode (its
ephemeral port, found with psutil) and the station in ``udpout`` mode (the emulator in udpin).
"""

from __future__ import annotations

import socket
import time

import pytest

from tests.support.badbytes import bad_datagrams
from tests.support.links import Sender
from tests.support.procs import emu_stats, free_port, realtime, start_emu, start_gcs, stop, summary, udp_port_of


pytestmark = [pytest.mark.slow, pytest.mark.exclusive]

FLIGHT_S = 16.0
# the fuzz goes through the emulator's uplink model: room for it (tc's default limit is 1000)
LINK = "delay 250ms limit 20000"
N_EACH = 50_000  # into each process: 100 000 in all


# The station told its vehicle's sysid, as a deployed one is: with target_system = 0 it follows
# the first autopilot heartbeat it hears, and the flood holds valid heartbeats of other
# systems that can arrive first (docs/reliability.md; signing is the cure for that race)
KNOWN_TARGET = ("station.target_system=1",)
# The three flights in the real-time mode (where permitted): the fuzzed station parses ~3 500 bad
# datagrams/s on top of its flight, and beside two CPU hogs at normal priority it got a share of
# a core too small for both: 379 telemetry samples against the clean flight's 754 (a user's run,
# 2026-12-22), the receive buffer overflowing with good and bad datagrams alike. What this file
# checks is that bad bytes cost nothing but themselves, not how a starved process degrades; a
# deployed station that must hold its timing on a shared host runs with --realtime.
RT = realtime()
# the vehicles' duration is an upper bound (stopped after their stations): counted from their own
# start, which on a busy host can come seconds before their station's
VEHICLE_MORE_S = 60.0
# a reference flight whose own control ticks were later than this (p99) was disturbed by the host
ON_TIME_P99_MS = 5.0


def _flight_std(out, duration):
    port = free_port()
    gcs = start_gcs(out, f"udpin:127.0.0.1:{port}", duration, *KNOWN_TARGET, extra=RT)
    time.sleep(0.3)
    emu = start_emu(out / "emu.log", f"udpout:127.0.0.1:{port}", duration + VEHICLE_MORE_S, LINK, LINK, extra=RT)
    return gcs, emu


def _flight_reversed(out, duration):
    port = free_port()
    emu = start_emu(out / "emu.log", f"udpin:127.0.0.1:{port}", duration + VEHICLE_MORE_S, LINK, LINK, extra=RT)
    time.sleep(0.3)
    gcs = start_gcs(out, f"udpout:127.0.0.1:{port}", duration, *KNOWN_TARGET, extra=RT)
    return gcs, emu


@pytest.fixture(scope="module")
def fuzzed_flights(tmp_path_factory):
    base = tmp_path_factory.mktemp("badbytes")
    to_emu = [d for _, d in bad_datagrams(N_EACH, seed=11, peer_sysid=255)]
    to_gcs = [d for _, d in bad_datagrams(N_EACH, seed=12, peer_sysid=1)]
    clean = _flight_std(base / "clean", FLIGHT_S)
    fz_emu = _flight_std(base / "fuzz_emu", FLIGHT_S)
    fz_gcs = _flight_reversed(base / "fuzz_gcs", FLIGHT_S)
    procs = [*clean, *fz_emu, *fz_gcs]
    try:
        # bound at the start of each process's run: six processes starting at once on a busy host
        # took more than the default 10 s (the fixture failed with all six still importing)
        emu_port = udp_port_of(fz_emu[1], 40.0)
        gcs_port = udp_port_of(fz_gcs[0], 40.0)
        time.sleep(1.0)
        deadline = time.monotonic() + FLIGHT_S - 2.5
        senders = [Sender(("127.0.0.1", emu_port), to_emu, N_EACH / (FLIGHT_S - 3.5), deadline),
                   Sender(("127.0.0.1", gcs_port), to_gcs, N_EACH / (FLIGHT_S - 3.5), deadline)]
        for s in senders:
            s.start()
        for s in senders:
            s.join(timeout=FLIGHT_S + 5)
        for g in (clean[0], fz_emu[0], fz_gcs[0]):
            g.wait(timeout=FLIGHT_S + 20)
    finally:
        stop(*procs)
    rc = {name: (g.returncode, e.returncode) for name, (g, e) in
          (("clean", clean), ("fuzz_emu", fz_emu), ("fuzz_gcs", fz_gcs))}
    return {"base": base, "sent": [s.sent for s in senders], "rc": rc,
            "clean": summary(base / "clean"), "fuzz_emu": summary(base / "fuzz_emu"),
            "fuzz_gcs": summary(base / "fuzz_gcs"),
            "emu_stats": {n: emu_stats(base / n / "emu.log") for n in ("clean", "fuzz_emu", "fuzz_gcs")}}


def test_at_least_100k_bad_datagrams_went_in_and_nothing_crashed(fuzzed_flights):
    f = fuzzed_flights
    assert sum(f["sent"]) >= 100_000, f["sent"]
    assert all(rc == (0, 0) for rc in f["rc"].values()), f["rc"]
    for name in ("fuzz_emu", "fuzz_gcs"):
        assert f[name]["internal_errors"] == 0
        assert f["emu_stats"][name]["io"]["internal_errors"] == 0
        # a station busy with a flood is not a runaway: the real-time watchdog left it alone (a
        # fresh clone's CI saw the fuzzed station demoted to SCHED_OTHER, then starved)
        assert f[name]["realtime"]["watchdog_fired"] == 0, f[name]["realtime"]


def test_bad_input_is_counted(fuzzed_flights):
    f = fuzzed_flights
    core = f["emu_stats"]["fuzz_emu"]["core"]
    # what the kernel delivered is counted; on a loaded machine the kernel drops part of a
    # 4 000 datagram/s flood at a full receive buffer before the process sees it (44 367 and
    # 47 139 of 50 000 seen at load 3-4), so the count is held to 80 %, not to what was sent
    rx = f["emu_stats"]["fuzz_emu"]["io"]["rx_datagrams"]
    assert rx >= 0.8 * N_EACH
    assert core["rx_bad"] > 0.5 * rx and core["rx_unknown"] > 0
    assert core["commands_rejected"].get("wrong_source", 0) > 0  # strangers' valid commands refused
    assert core["params_set"] == 0  # nobody but the station may set FS_TIMEOUT_S
    g = f["fuzz_gcs"]["counters"]
    assert g["rx_bad"] > 0.4 * N_EACH and g["rx_other_system"] > 0
    assert f["clean"]["counters"]["rx_bad"] == 0


@pytest.mark.parametrize("name", ["fuzz_emu", "fuzz_gcs"])
def test_tracking_matches_a_clean_flight(fuzzed_flights, name):
    clean, fz = fuzzed_flights["clean"], fuzzed_flights[name]
    assert fz["status"] == clean["status"], (fz["status"], clean["status"])
    # and the clean flight settles, where its ticks were on time: beside two CPU hogs and the
    # flood's senders even the clean flight's ticks ran 10 ms late (p99) and all three ended in
    # a limit cycle; there the comparison above is the check (the report names the host's load)
    clean_late = clean["timing"]["tick_late_ms"]["p99"]
    assert clean["status"] == "settled" or clean_late > ON_TIME_P99_MS, (clean["status"], clean_late)
    # three live flights side by side on 2 cores (six processes and two senders): on a loaded
    # machine two identical flights differ by more than the fuzz does (0.469 vs 0.546 rad·s seen
    # at load 3.7); 20 % still tells a fuzzed loop apart from a disturbed one (ours settle, final
    # error below 0.02 rad, no failsafe)
    assert fz["iae_theta_rad_s"] == pytest.approx(clean["iae_theta_rad_s"], rel=0.20)
    assert fz["final_abs_error_rad"] < 0.02
    texts = [e["text"] for e in fz["events"]]
    assert not any(t.startswith("failsafe") or "restarted" in t for t in texts), texts


def test_vehicle_took_every_command_the_station_sent(fuzzed_flights):
    """Bad datagrams cost nothing but themselves: the vehicle failsafe never engaged while the
    station flew, and it accepted about as many commands as in the clean flight."""
    st = fuzzed_flights["emu_stats"]
    for name in ("fuzz_emu", "fuzz_gcs"):
        texts = [e["text"] for e in fuzzed_flights[name]["events"]]
        assert not any(t.startswith("vehicle: failsafe") for t in texts), texts
        assert st[name]["core"]["commands_accepted"] >= 0.9 * st["clean"]["core"]["commands_accepted"]


def test_station_telemetry_loss_is_only_the_bad_datagrams(fuzzed_flights):
    clean, fz = fuzzed_flights["clean"], fuzzed_flights["fuzz_gcs"]
    # the flights run side by side on a shared 2-core host and the fuzzed station also parses
    # ~3 000 bad datagrams/s: a few % of good telemetry may be lost to load (measured 96-100 % on
    # an idle host, 92.9 % beside stress-ng --cpu 2)
    # a sample the station read over 100 ms after it came is received but not flown (backlog_dropped)
    received = fz["telemetry_samples"] + fz["backlog_dropped"]
    assert received >= 0.90 * (clean["telemetry_samples"] + clean["backlog_dropped"])


def _leaks_to_stranger(listener_is_station: bool, tmp_path) -> int:
    """Fly 4 s; a stranger sends garbage at 1 kHz for 0.5 s to the udpin side; count the frames
    the stranger receives back."""
    port = free_port()
    if listener_is_station:
        gcs = start_gcs(tmp_path, f"udpin:127.0.0.1:{port}", 8.0)
        time.sleep(0.3)
        emu = start_emu(tmp_path / "emu.log", f"udpout:127.0.0.1:{port}", 12.0)
    else:
        emu = start_emu(tmp_path / "emu.log", f"udpin:127.0.0.1:{port}", 12.0)
        time.sleep(0.3)
        gcs = start_gcs(tmp_path, f"udpout:127.0.0.1:{port}", 8.0)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.1)
    got = 0
    try:
        time.sleep(3.0)
        for _ in range(500):  # 1 kHz for 0.5 s
            s.sendto(b"\x00garbage", ("127.0.0.1", port))
            time.sleep(0.001)
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            try:
                s.recv(4096)
                got += 1
            except socket.timeout:
                pass
    finally:
        s.close()
        stop(gcs, emu)
    return got


def test_garbage_to_the_station_udpin_port_does_not_redirect_commands(tmp_path):
    assert _leaks_to_stranger(True, tmp_path) == 0


def test_garbage_to_the_vehicle_udpin_port_does_not_redirect_telemetry(tmp_path):
    assert _leaks_to_stranger(False, tmp_path) == 0
