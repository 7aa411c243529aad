"""rps-netem as a real subprocess on 127.0.0.1: what a user sees at the far end of the relay.

Delays are measured end to end with CLOCK_MONOTONIC, which all processes on the host share:
the sender stamps the payload, the receiver subtracts. Every loop is bounded in count and time.
"""

from __future__ import annotations

import json
import os
import selectors
import signal
import socket
import struct
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy import stats

from tests.support.busy_host import arrival_s, realtime, stamp_arrivals


# Alone (make test's second part): the delays are held to +-2 ms of the spec; a fresh clone's run of
# 2026-12-15 beside the first files and the background compile saw the first 4 of 300 packets 4-14 ms
# late (a mean 2.2 ms over).
pytestmark = [pytest.mark.slow, pytest.mark.timeout(60), pytest.mark.exclusive]

STAMP = struct.Struct("!Id")  # sequence number, send time (monotonic s)
CLOCK_SLACK_S = 0.0002


def _udp(bind_port: int = 0) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    s.bind(("127.0.0.1", bind_port))
    return s


def _read_json_line(proc: subprocess.Popen, timeout_s: float) -> dict:
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    try:
        if not sel.select(timeout_s):
            raise AssertionError("rps-netem printed nothing in time")
        line = proc.stdout.readline()
    finally:
        sel.close()
    assert line, (f"rps-netem exited early: rc={proc.poll()} "
                  f"stderr={proc.stderr.read() if proc.poll() is not None else ''}")
    return json.loads(line)


def _heartbeat(sysid: int = 255) -> bytes:
    from pymavlink.dialects.v20 import common as mavlink

    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=190)
    return mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4).pack(mav)


def test_junk_or_a_spoofed_frame_does_not_take_the_reply_address(relay_factory):
    """Issue 11, item 5: junk from another port, or a valid frame from it while the client
    talks, does not redirect the downlink."""
    r = relay_factory()
    attacker = _udp()
    attacker.settimeout(0.3)
    r.sink.settimeout(5)
    r.client.settimeout(5)
    try:
        r.client.sendto(_heartbeat(), r.listen)
        r.sink.recv(100)
        for k in range(20):  # the real client keeps talking; the attacker sends junk and a copy
            r.client.sendto(_heartbeat(), r.listen)
            attacker.sendto(b"\x00", r.listen)
            attacker.sendto(_heartbeat(), r.listen)
            for _ in range(3):
                r.sink.recv(100)
        r.sink.sendto(b"downlink", r.forward_local)
        assert r.client.recv(100) == b"downlink"
        with pytest.raises(socket.timeout):
            attacker.recv(100)
        assert r.stop()["client_changes_refused"] >= 40
    finally:
        attacker.close()


class Relay:
    """A running rps-netem with a client socket (listen side) and a sink (forward side)."""

    def __init__(self, uplink: str = "", downlink: str = "", seed: int = 3):
        self.sink = _udp()
        self.client = _udp()
        cmd = [sys.executable, "-m", "rps_vehicle_emu.link.cli", "--listen", "udp:127.0.0.1:0",
               "--forward", f"udp:127.0.0.1:{self.sink.getsockname()[1]}", "--uplink", uplink,
               "--downlink", downlink, "--seed", str(seed), "--stats-interval", "0",
               # real-time where permitted: these tests hold its delays to 1-2 ms (busy_host.realtime)
               *realtime()]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ready = _read_json_line(self.proc, 15.0)
        assert ready["event"] == "ready"
        host, port = ready["listen"].removeprefix("udp:").rsplit(":", 1)
        self.listen = (host, int(port))
        host, port = ready["forward_local"].removeprefix("udp:").rsplit(":", 1)
        self.forward_local = (host, int(port))

    def stop(self) -> dict:
        self.proc.send_signal(signal.SIGTERM)
        try:
            out, err = self.proc.communicate(timeout=10)
        finally:
            self.sink.close()
            self.client.close()
        assert self.proc.returncode == 0, err
        last = [json.loads(line) for line in out.splitlines() if line.startswith("{")][-1]
        assert last["event"] == "stats"
        return last

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)


@pytest.fixture
def relay_factory():
    made: list[Relay] = []

    def make(**kw) -> Relay:
        r = Relay(**kw)
        made.append(r)
        return r

    yield make
    for r in made:
        r.kill()


def send_and_measure(tx: socket.socket, dest, rx: socket.socket, n: int, rate_hz: float,
                     expect_s: float) -> tuple[np.ndarray, set]:
    """Send n stamped datagrams at rate_hz; collect until all arrive or expect_s after the last."""
    rx.setblocking(False)
    stamp_arrivals(rx)  # each datagram timed at its arrival, not at this (normal-priority) reader's wake-up
    sel = selectors.DefaultSelector()
    sel.register(rx, selectors.EVENT_READ)
    delays, seen = [], set()
    t0 = time.monotonic()
    sent = 0
    deadline = t0 + n / rate_hz + expect_s + 1.0
    while time.monotonic() < deadline and len(seen) < n:
        now = time.monotonic()
        if sent < n and now >= t0 + sent / rate_hz:
            tx.sendto(STAMP.pack(sent, time.monotonic()), dest)
            sent += 1
            continue
        next_tx = t0 + sent / rate_hz if sent < n else deadline
        for _ in sel.select(max(0.0, min(next_tx, deadline) - time.monotonic())):
            while True:
                try:
                    data, anc, _, _ = rx.recvmsg(65535, 64)
                except BlockingIOError:
                    break
                t_rx = arrival_s(anc)
                seq, t_tx = STAMP.unpack(data[: STAMP.size])
                seen.add(seq)
                delays.append(t_rx - t_tx)
    sel.close()
    return np.array(delays), seen


def test_fixed_delay_is_accurate_and_never_early(relay_factory):
    r = relay_factory(uplink="delay 100ms")
    delays, seen = send_and_measure(r.client, r.listen, r.sink, n=300, rate_hz=200, expect_s=0.2)
    stats_ = r.stop()
    assert len(seen) == 300  # nothing lost on a perfect link
    assert delays.min() >= 0.100 - CLOCK_SLACK_S  # never early
    assert abs(delays.mean() - 0.100) <= 0.002
    err = stats_["uplink"]["sched_error_ms"]
    assert err["n"] == 300 and err["min"] >= 0.0 and err["p50"] <= 1.0


def test_jittered_delay_matches_the_configured_distribution(relay_factory):
    r = relay_factory(uplink="delay 50ms 20ms")
    delays, seen = send_and_measure(r.client, r.listen, r.sink, n=800, rate_hz=200, expect_s=0.2)
    r.stop()
    assert len(seen) == 800
    assert delays.min() >= 0.030 - CLOCK_SLACK_S
    reference = np.linspace(0.030, 0.070, 4001)  # U[30 ms, 70 ms), the tc default distribution
    assert stats.wasserstein_distance(delays, reference) <= 0.001
    # same shape once the sub-ms relay latency is removed (KS alone would flag any offset)
    shifted = delays - (np.median(delays) - 0.050)
    assert stats.kstest(shifted, stats.uniform(0.030, 0.040).cdf).pvalue > 1e-3


def test_downlink_loss_and_delay_back_to_the_client(relay_factory):
    r = relay_factory(uplink="", downlink="delay 30ms loss 20%")
    hello = _heartbeat()
    r.client.sendto(hello, r.listen)  # the relay learns the client's address from this (valid MAVLink)
    r.sink.settimeout(5)
    assert r.sink.recv(100) == hello
    n = 1000
    delays, seen = send_and_measure(r.sink, r.forward_local, r.client, n=n, rate_hz=400, expect_s=0.2)
    stats_ = r.stop()
    lost = n - len(seen)
    ci = stats.binomtest(lost, n).proportion_ci(confidence_level=0.999, method="wilson")
    assert ci.low <= 0.2 <= ci.high
    assert stats_["downlink"]["lost"] == lost  # every loss was one the model was told to make
    assert delays.min() >= 0.030 - CLOCK_SLACK_S and abs(np.mean(delays) - 0.030) <= 0.002


def test_malformed_and_odd_datagrams_pass_through_untouched(relay_factory):
    r = relay_factory(uplink="delay 5ms")
    rng = np.random.default_rng(0)
    payloads = [b"", b"\xfd", bytes(rng.integers(0, 256, 60000, dtype=np.uint8))] + \
               [bytes(rng.integers(0, 256, int(k), dtype=np.uint8)) for k in rng.integers(1, 300, 20)]
    r.sink.settimeout(5)
    got = []
    for p in payloads:
        r.client.sendto(p, r.listen)
        got.append(r.sink.recv(65535))
    assert got == payloads
    assert r.proc.poll() is None
    stats_ = r.stop()
    assert stats_["uplink"]["forwarded"] == len(payloads)


@pytest.mark.parametrize("spec,token", [("delay 100", "'100'"), ("loss 5", "'5'"), ("wobble 3%", "'wobble'")])
def test_bad_spec_exits_2_naming_the_token(spec, token):
    proc = subprocess.run([sys.executable, "-m", "rps_vehicle_emu.link.cli", "--listen", "udp:127.0.0.1:0",
                           "--forward", "udp:127.0.0.1:9", "--downlink", spec],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert "--downlink" in proc.stderr and token in proc.stderr


def test_console_script_is_installed_and_shows_help():
    exe = os.path.join(os.path.dirname(sys.executable), "rps-netem")
    proc = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0 and "--uplink" in proc.stdout
