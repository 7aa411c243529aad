"""The conventions a newcomer meets: one connection grammar, mode names, the warnings for silent
wrong states, the status line (pure parts)."""

from __future__ import annotations

import io
import math

import pytest

from rps_gcs.connection import Endpoint, parse_connection
from rps_gcs.mavlink.modes import mode_name
from rps_gcs.session.checks import RTT_SUSTAIN_S, RunChecks, pilot_notices
from rps_gcs.shell.console import Console, status_line
from rps_gcs.station import LinkEstimate
from rps_gcs.status import Status


def test_udp_takes_the_options_direction_and_every_form_is_accepted():
    assert parse_connection("udp:127.0.0.1:14550") == Endpoint("udpin", "127.0.0.1", 14550)
    assert parse_connection("udp:127.0.0.1:14550", "--gcs", udp_means="udpout").kind == "udpout"
    assert parse_connection("udpin:0.0.0.0:14550") == Endpoint("udpin", "0.0.0.0", 14550)
    assert str(parse_connection("udpin:[::1]:14550")) == "udpin:[::1]:14550"
    assert parse_connection("/dev/ttyACM0") == Endpoint("serial", "/dev/ttyACM0", 57600)
    with pytest.raises(ValueError, match=r"--forward 'udpin:1.2.3.4:5': udpin is not taken here"):
        parse_connection("udpin:1.2.3.4:5", "--forward", ("udpout",))
    with pytest.raises(ValueError, match=r"port 0 cannot be sent to"):
        parse_connection("udpout:127.0.0.1:0")


def test_the_relay_and_the_emulator_parse_with_the_same_grammar():
    from rps_vehicle_emu.emu.process import parse_endpoint
    from rps_vehicle_emu.link.relay import parse_udp_address

    assert parse_endpoint("udp:127.0.0.1:14550").kind == "udpout"
    assert parse_udp_address("udpin:0.0.0.0:14551").host == "0.0.0.0"
    assert parse_udp_address("127.0.0.1:14551").port == 14551  # the bare form stays


@pytest.mark.parametrize("autopilot, custom_mode, name", [
    (0, 0x101, "REMOTE"), (0, 1, "mode 1"), (3, 15, "GUIDED"), (3, 5, "FBWA"), (12, 6 << 16, "OFFBOARD"),
    (12, (4 << 16) | (3 << 24), "AUTO.LOITER"), (3, 99, "mode 99"), (3, None, "-")])
def test_modes_have_names_in_the_three_dialects(autopilot, custom_mode, name):
    assert mode_name(autopilot, custom_mode) == name


def test_a_round_trip_far_from_the_configured_one_is_said_once_after_it_lasts():
    checks = RunChecks(0.25, 0.25, "known")
    far = LinkEstimate(True, 0.5, 0.5, 1.0)
    assert checks.link(10.0, far) == []
    assert checks.link(10.0 + RTT_SUSTAIN_S / 2, far) == []
    (text, level, key), = checks.link(10.0 + RTT_SUSTAIN_S, far)
    assert level == "WARN" and "1.00 s" in text and "0.50 s" in text and "known horizon" in text
    assert checks.link(20.0, far) == []  # once
    near = RunChecks(0.25, 0.25, "known")
    assert all(near.link(t, LinkEstimate(True, 0.26, 0.26, 0.52)) == [] for t in range(10))


def test_no_vehicle_and_a_pilot_mismatch_are_said():
    assert RunChecks.at_end(False, "udpin:127.0.0.1:14550")[0][1] == "ERROR"
    assert RunChecks.at_end(True, "x") == []
    assert "stick is ignored" in pilot_notices("profile", "udpin:127.0.0.1:14600")[0][0]
    assert "no stick can arrive" in pilot_notices("manual_control", None)[0][0]
    assert pilot_notices("manual_control", "udpin:127.0.0.1:14600") == []


def _status(**kw) -> Status:
    base = dict(t_s=12.0, heard=True, phase="IN_MODE", mode="GUIDED", rtt_s=0.52, loss=0.02, gamma_rad=0.1,
                gamma_ref_rad=0.11, n_yc_g=1.05, lambda_hat=0.12, failsafe=False)
    return Status(**{**base, **kw})


def test_the_status_line_says_mode_link_gamma_command_and_failsafe():
    line = status_line(_status())
    for part in ("GUIDED (in_mode)", "RTT 0.52 s", "loss 2%", "γ +5.73°", "γ_ref +6.30°", "n_yc 1.05 g",
                 "λ̂ 0.120", "failsafe no"):
        assert part in line
    assert "failsafe YES" in status_line(_status(failsafe=True))
    assert "RTT -" in status_line(_status(rtt_s=math.nan))
    assert "waiting for a vehicle on udpin:x" in status_line(_status(heard=False), "udpin:x")


def test_plain_console_lines_when_not_a_terminal(tmp_path):
    with (tmp_path / "out.txt").open("w") as f:
        c = Console(f)
        c.event("[rps-gcs 1.0] INFO: hello")
        c.status(_status())
        c.close()
    lines = (tmp_path / "out.txt").read_text().splitlines()
    assert lines[0] == "[rps-gcs 1.0] INFO: hello" and lines[1].startswith("status: t   12.0 s | GUIDED")


def test_rich_live_console_on_a_terminal(tmp_path):
    import io

    buf = io.StringIO()
    c = Console(buf, live=True)
    c.event("an event")
    c.status(_status())
    c.close()
    assert "an event" in buf.getvalue()


def test_emulator_lines_are_readable_and_json_is_kept_for_machines():
    import json

    from rps_vehicle_emu.emu.console import human_line

    ready = json.dumps({"event": "ready", "endpoint": "udpout:127.0.0.1:14550", "bound_port": 40000, "sysid": 1,
                        "plant_rate_hz": 500.0})
    assert human_line(ready) == "rps-emu: ready on udpout:127.0.0.1:14550 (local port 40000), sysid 1, plant 500 Hz"
    assert human_line("not json") == "not json"


def _options_without_help(p, name: str) -> list[str]:
    import argparse

    out = []
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for sub, sp in a.choices.items():
                out += _options_without_help(sp, f"{name} {sub}")
        elif not isinstance(a, argparse._HelpAction) and not a.help:
            out.append(f"{name}: {'/'.join(a.option_strings) or a.dest}")
    return out


def test_every_option_of_every_tool_says_what_it_does():
    """Issue 31, item 3: `rps-gcs --help` had no text for --set, `rps-ident tlog --help` for
    none of its options."""
    from rps_gcs.cli import _parser as gcs
    from rps_gcs.ident.cli import parser as ident
    from rps_vehicle_emu.emu.cli import _parser as emu
    from rps_vehicle_emu.link.cli import _parser as netem

    missing = [m for name, make in (("rps-gcs", gcs), ("rps-ident", ident), ("rps-emu", emu), ("rps-netem", netem))
               for m in _options_without_help(make(), name)]
    assert missing == []


def test_the_console_summary_rounds_what_the_file_keeps():
    """Issue 31, item 5: λ̂ was printed with 17 digits; the console gives four significant
    digits, summary.json every one."""
    from rps_gcs.cli import _sig4

    assert _sig4(0.023146245940889806) == 0.02315 and _sig4(0.5282034957107169) == 0.5282
    assert _sig4("settled") == "settled" and _sig4(None) is None and math.isnan(_sig4(math.nan))


class _FakeTerminal(io.StringIO):
    """A terminal's bytes: a stream that says it is a tty, where another writer (Rerun's logger on
    the same terminal) can write too."""

    def isatty(self) -> bool:
        return True


def test_on_a_terminal_stderr_shares_every_status_line_is_a_line_of_its_own():
    term = _FakeTerminal()
    c = Console(term, stderr_tty=True)
    assert not c.live
    c.status(_status(t_s=1.0))
    term.write("[2026-12-25T13:20:36Z WARN  re_grpc_server] a client went away\n")  # fd 2, mid-run
    c.event("[rps-gcs 1.5] INFO: an event")
    c.status(_status(t_s=2.0))
    c.close()
    lines = term.getvalue().splitlines()
    assert [line[:12] for line in lines] == ["status: t   ", "[2026-12-25T", "[rps-gcs 1.5", "status: t   "]
    assert "\r" not in term.getvalue()  # nothing rewritten in place: no other line can land on one


def test_the_status_line_stays_at_the_bottom_only_when_stderr_goes_elsewhere():
    assert Console(_FakeTerminal(), stderr_tty=False).live
    assert not Console(_FakeTerminal(), stderr_tty=True).live
    assert not Console(io.StringIO(), stderr_tty=False).live  # a pipe or a file: plain lines


CHILD = """
import os, sys
from rps_gcs.shell.console import Console
from rps_gcs.status import Status
st = Status(t_s=1.0, heard=True, phase="FLYING", mode="REMOTE", rtt_s=0.5, loss=0.0, gamma_rad=0.0,
            gamma_ref_rad=0.0, n_yc_g=1.0, lambda_hat=0.0, failsafe=False)
c = Console()
c.status(st)
os.write(2, b"[WARN  re_grpc_server] written to fd 2 as Rerun's Rust logger does\\n")
c.status(st)
c.close()
print("live" if c.live else "lines", flush=True)
"""


def test_on_a_real_terminal_rerun_s_stderr_lines_start_a_line_of_their_own():
    import os
    import pty
    import select
    import subprocess
    import sys
    import time

    master, slave = pty.openpty()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    p = subprocess.Popen([sys.executable, "-c", CHILD], stdin=slave, stdout=slave, stderr=slave, env=env)
    os.close(slave)
    out, t_end = b"", time.monotonic() + 60.0
    while time.monotonic() < t_end:
        ready, _, _ = select.select([master], [], [], 0.5)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            out += chunk
        elif p.poll() is not None:
            break
    os.close(master)
    assert p.wait(timeout=30) == 0, out
    lines = out.decode().replace("\r\n", "\n").split("\n")
    assert "[WARN  re_grpc_server] written to fd 2 as Rerun's Rust logger does" in lines
    assert sum(line.startswith("status: t    1.0 s | REMOTE") for line in lines) == 2 and "lines" in lines
