"""Issue 28: hostile input to the emulator, round 3. Commands with NaN, inf or out-of-range
parameters are answered with a refusal (item 8; no sockets: the core is fed frames); the
rps-emu command line refuses a weak signing key (item 4) and a symlinked replay table (item 3)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mv

from rps_vehicle_emu.emu.cli import main as emu_main
from rps_vehicle_emu.emu.config import load_emu_config
from rps_vehicle_emu.emu.personalities import make_emulated_vehicle
from tests.support.mav_peer import MavPeer

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "emu.toml"
UNIX0 = 1.75e9
NAN, INF = float("nan"), float("inf")
GUIDED_MODE = 15
CUSTOM = float(mv.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)


def make_core(personality: str):
    cfg = load_emu_config(CONFIG, ["uncertainty.enabled=false", f"personality={personality}"])
    return make_emulated_vehicle(cfg.file, cfg.airframe, boot_unix_s=UNIX0)


class Gcs(MavPeer):
    def send(self, msg) -> bytes:
        return self.frame(msg)

    def acks(self, frames: list[bytes]) -> list:
        return [m for m in self.parse(frames) if m.get_type() == "COMMAND_ACK"]


def command(gcs: Gcs, kind: str, cmd: int, p1: float, p2: float) -> bytes:
    if kind == "COMMAND_LONG":
        return gcs.send(gcs.mav.command_long_encode(1, 1, cmd, 0, p1, p2, 0, 0, 0, 0, 0))
    return gcs.send(gcs.mav.command_int_encode(1, 1, 0, cmd, 0, 0, p1, p2, 0, 0, 0, 0, 0))


def ask(core, gcs: Gcs, frame: bytes, t_s: float = 0.1) -> list:
    core.receive(t_s, frame)
    return gcs.acks(core.poll(t_s))


@pytest.mark.parametrize("kind", ["COMMAND_LONG", "COMMAND_INT"])
@pytest.mark.parametrize("p1, p2", [(NAN, GUIDED_MODE), (CUSTOM, NAN), (INF, GUIDED_MODE), (CUSTOM, -INF),
                                    (1e30, GUIDED_MODE), (CUSTOM, 1e30), (CUSTOM, -1.0), (CUSTOM, 15.5),
                                    (-1.0, GUIDED_MODE)])
def test_a_do_set_mode_with_nonsense_parameters_is_denied_not_ignored(kind, p1, p2):
    core, gcs = make_core("ardupilot"), Gcs()
    before = core.plane_mode
    (ack,) = ask(core, gcs, command(gcs, kind, mv.MAV_CMD_DO_SET_MODE, p1, p2))
    assert ack.command == mv.MAV_CMD_DO_SET_MODE and ack.result == mv.MAV_RESULT_DENIED
    assert (ack.target_system, ack.target_component) == (255, 190)
    assert core.plane_mode == before
    assert core.counters.commands_rejected.get("bad_param") == 1


def test_a_good_do_set_mode_still_changes_the_mode():
    core, gcs = make_core("ardupilot"), Gcs()
    (ack,) = ask(core, gcs, command(gcs, "COMMAND_LONG", mv.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED_MODE))
    assert ack.result == mv.MAV_RESULT_ACCEPTED and core.plane_mode == GUIDED_MODE


@pytest.mark.parametrize("personality", ["rps", "ardupilot"])
@pytest.mark.parametrize("kind", ["COMMAND_LONG", "COMMAND_INT"])
@pytest.mark.parametrize("cmd", [mv.MAV_CMD_SET_MESSAGE_INTERVAL, mv.MAV_CMD_GET_MESSAGE_INTERVAL,
                                 mv.MAV_CMD_REQUEST_MESSAGE, mv.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
                                 mv.MAV_CMD_DO_SET_MODE, mv.MAV_CMD_COMPONENT_ARM_DISARM])
@pytest.mark.parametrize("value", [NAN, INF, -INF, 3e38])
def test_every_command_with_non_finite_parameters_gets_one_refusing_ack(personality, kind, cmd, value):
    core, gcs = make_core(personality), Gcs()
    acks = ask(core, gcs, command(gcs, kind, cmd, value, value))
    assert [a.command for a in acks] == [cmd]
    if cmd != mv.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:  # that one has no parameter to refuse
        assert acks[0].result != mv.MAV_RESULT_ACCEPTED


def test_a_handler_that_raises_is_answered_failed(monkeypatch):
    core, gcs = make_core("rps"), Gcs()

    def boom(now_s, m):
        raise ValueError("cannot convert float NaN to integer")

    monkeypatch.setattr(core.commands, "personality", boom)
    (ack,) = ask(core, gcs, command(gcs, "COMMAND_LONG", mv.MAV_CMD_DO_SET_MODE, NAN, NAN))
    assert ack.command == mv.MAV_CMD_DO_SET_MODE and ack.result == mv.MAV_RESULT_FAILED


# --- the command line: weak keys (item 4), a symlinked replay table (item 3) --------------------

def run_emu(*args: str) -> int:
    return emu_main(["--config", str(CONFIG), "--duration", "0.01", "--gcs", "udpout:127.0.0.1:9", *args])


def key_file(tmp_path: Path, data: bytes, mode: int) -> Path:
    p = tmp_path / "key.bin"
    p.write_bytes(data)
    p.chmod(mode)
    return p


def one_error_line(capsys, *words: str) -> str:
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if ln]
    assert len(err) == 1, err
    assert all(w in err[0] for w in words), err[0]
    return err[0]


@pytest.mark.parametrize("mode", [0o666, 0o644, 0o660])
def test_rps_emu_refuses_a_key_file_others_can_read_or_write(tmp_path, capsys, mode):
    key = key_file(tmp_path, hashlib.sha256(b"good").digest(), mode)
    assert run_emu("--signing-key-file", str(key)) == 2
    one_error_line(capsys, "rps-emu: --signing-key-file", str(key), f"{mode:04o}", "chmod 600")


@pytest.mark.parametrize("data, why", [(bytes(32), "all-zero"), (b"\xff" * 32, "low-entropy")])
def test_rps_emu_refuses_a_key_that_is_no_secret(tmp_path, capsys, data, why):
    key = key_file(tmp_path, data, 0o600)
    assert run_emu("--signing-key-file", str(key)) == 2
    one_error_line(capsys, "rps-emu: --signing-key-file", str(key), why)


def test_rps_emu_refuses_a_symlinked_signing_state(tmp_path, capsys):
    key = key_file(tmp_path, hashlib.sha256(b"good").digest(), 0o600)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (tmp_path / "key.bin.streams.json").symlink_to(victim)
    assert run_emu("--signing-key-file", str(key)) == 2
    one_error_line(capsys, "rps-emu: --signing-state", "key.bin.streams.json", "symbolic link")
    assert victim.read_text() == "precious\n"


RTL_MODE = 11  # ArduPlane's RTL (ArduPlane/mode.h)


def test_a_spoofed_mode_change_is_the_unsigned_limit_and_signing_closes_it():
    """Item 2: a stranger spoofing the station's own (255, 190) gets DO_SET_MODE RTL through on an
    unsigned link, as on a real ArduPlane (nothing in the frame tells it apart). With signing
    the unsigned spoof is dropped before any handler (no ACK, mode unchanged), and the station's
    signed command still changes the mode."""
    from rps_gcs.mavlink import signing

    spoof = Gcs()
    unsigned_core = make_core("ardupilot")
    (ack,) = ask(unsigned_core, spoof, command(spoof, "COMMAND_LONG", mv.MAV_CMD_DO_SET_MODE, CUSTOM, RTL_MODE))
    assert ack.result == mv.MAV_RESULT_ACCEPTED and unsigned_core.plane_mode == RTL_MODE  # the limit

    key = hashlib.sha256(b"issue 28 item 2").digest()
    cfg = load_emu_config(CONFIG, ["uncertainty.enabled=false", "personality=ardupilot"])
    core = make_emulated_vehicle(cfg.file, cfg.airframe, boot_unix_s=UNIX0, signing_key=key)
    before = core.plane_mode
    assert ask(core, spoof, command(spoof, "COMMAND_LONG", mv.MAV_CMD_DO_SET_MODE, CUSTOM, RTL_MODE)) == []
    assert core.plane_mode == before and before != RTL_MODE
    assert core.signing_counters.rejected_unsigned >= 1

    station = Gcs()
    signing.enable(station.mav, key, UNIX0 + 1.0)
    signing.enable(station.rx, key, UNIX0 + 1.0, sign_outgoing=False)
    (ack,) = ask(core, station, command(station, "COMMAND_LONG", mv.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED_MODE))
    assert ack.result == mv.MAV_RESULT_ACCEPTED and core.plane_mode == GUIDED_MODE
