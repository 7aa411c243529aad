"""Issue 28, items 3 and 4: output files are never written through a planted symlink, and a
signing key others can read, or one that is no secret, is refused (rps-gcs, rps-ident)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from rps_gcs.airframe.profile import write_profile
from rps_gcs.cli import main
from rps_gcs.ident.cli import main as ident_main
from rps_gcs.mavlink import signing
from rps_gcs.shell.outputs import reserve_space, write_json_atomic
from rps_gcs.tlog import TlogWriter

GCS = str(Path(__file__).resolve().parents[2] / "configs" / "gcs.toml")
PRECIOUS = b"someone else's file\n"


def run_cli(*args: str) -> int:
    return main(["--config", GCS, "--duration", "0.01", *args])


def planted(tmp_path: Path, link: Path) -> Path:
    """A file someone cares about and a symlink to it at ``link``."""
    victim = tmp_path / "victim.txt"
    victim.write_bytes(PRECIOUS)
    link.parent.mkdir(parents=True, exist_ok=True)
    link.symlink_to(victim)
    return victim


def one_error_line(capsys, *words: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert all(w in err[0] for w in words), err[0]
    return err[0]


@pytest.mark.parametrize("name", ["gcs.tlog", "run.rrd", "summary.json", "summary.json.tmp"])
def test_the_station_refuses_an_out_with_a_planted_symlink(tmp_path, capsys, name):
    out = tmp_path / "flight"
    victim = planted(tmp_path, out / name)
    assert run_cli("--out", str(out)) == 2
    one_error_line(capsys, "rps-gcs: --out", name, "symbolic link")
    assert victim.read_bytes() == PRECIOUS


def test_the_tlog_writer_never_writes_through_a_symlink(tmp_path):
    victim = planted(tmp_path, tmp_path / "gcs.tlog")
    with pytest.raises(OSError, match="gcs.tlog: is a symbolic link"):
        TlogWriter(tmp_path / "gcs.tlog")
    assert victim.read_bytes() == PRECIOUS


def test_the_summary_is_not_written_through_a_symlinked_temporary(tmp_path):
    """A link planted at summary.json.tmp after the reservation (a race with the station)."""
    path = tmp_path / "summary.json"
    victim = planted(tmp_path, tmp_path / "summary.json.tmp")
    with pytest.raises(OSError):
        write_json_atomic(path, {"status": "settled"})
    assert victim.read_bytes() == PRECIOUS
    assert not path.exists()


def test_the_reservation_replaces_a_planted_link_instead_of_filling_its_target(tmp_path):
    victim = planted(tmp_path, tmp_path / "summary.json.tmp")
    reserve_space(tmp_path / "summary.json.tmp", 4096)
    assert victim.read_bytes() == PRECIOUS
    assert not (tmp_path / "summary.json.tmp").is_symlink()
    write_json_atomic(tmp_path / "summary.json", {"status": "settled"})
    assert json.loads((tmp_path / "summary.json").read_text()) == {"status": "settled"}


def test_rps_ident_refuses_a_symlinked_profile_before_fitting(tmp_path, capsys):
    tlog = tmp_path / "flight.tlog"
    tlog.write_bytes(b"")
    victim = planted(tmp_path, tmp_path / "airframe.toml")
    assert ident_main(["tlog", str(tlog), "--profile-out", str(tmp_path / "airframe.toml")]) == 2
    one_error_line(capsys, "rps-ident: --profile-out", "airframe.toml", "symbolic link")
    assert victim.read_bytes() == PRECIOUS


def test_a_profile_is_never_written_through_a_symlink(tmp_path):
    from rps_gcs.airframe.profile import AirframeProfile

    victim = planted(tmp_path, tmp_path / "airframe.toml")
    with pytest.raises(OSError, match="symbolic link"):
        write_profile(tmp_path / "airframe.toml", AirframeProfile("small", V_trim_mps=22.0, T_bar_s=0.1))
    assert victim.read_bytes() == PRECIOUS


def test_the_signing_replay_table_is_never_saved_through_a_symlink(tmp_path):
    victim = planted(tmp_path, tmp_path / "key.streams.json")
    with pytest.raises(OSError, match="symbolic link"):
        signing.save_streams(tmp_path / "key.streams.json", {(0, 255, 190): 12345})
    assert victim.read_bytes() == PRECIOUS


def test_the_signing_replay_table_temporary_is_a_fresh_file(tmp_path):
    """The old code wrote KEYFILE.streams.json.tmp with write_text: a link there was followed."""
    victim = planted(tmp_path, tmp_path / "key.streams.json.tmp")
    signing.save_streams(tmp_path / "key.streams.json", {(0, 255, 190): 12345})
    assert victim.read_bytes() == PRECIOUS
    assert signing.load_streams(tmp_path / "key.streams.json") == {(0, 255, 190): 12345}


# --- item 4: weak keys ------------------------------------------------------------------------

def key_file(tmp_path: Path, data: bytes, mode: int = 0o600) -> Path:
    p = tmp_path / "key.bin"
    p.write_bytes(data)
    p.chmod(mode)
    return p


@pytest.mark.parametrize("mode", [0o666, 0o644, 0o640, 0o604, 0o620])
def test_the_station_refuses_a_key_file_others_can_read_or_write(tmp_path, capsys, mode):
    key = key_file(tmp_path, hashlib.sha256(b"good").digest(), mode)
    assert run_cli("--out", str(tmp_path / "out"), "--signing-key-file", str(key)) == 2
    one_error_line(capsys, "rps-gcs:", str(key), f"{mode:04o}", "chmod 600")


@pytest.mark.parametrize("data, why", [(bytes(32), "all-zero"), (b"\x07" * 32, "low-entropy"),
                                       (b"ab" * 16, "low-entropy")])
def test_the_station_refuses_a_key_that_is_no_secret(tmp_path, capsys, data, why):
    key = key_file(tmp_path, data)
    assert run_cli("--out", str(tmp_path / "out"), "--signing-key-file", str(key)) == 2
    one_error_line(capsys, "rps-gcs:", str(key), why)


def test_a_private_random_key_and_a_passphrase_are_still_taken(tmp_path):
    raw = hashlib.sha256(b"random enough").digest()
    assert signing.load_key(key_file(tmp_path, raw)) == raw
    phrase = tmp_path / "phrase.txt"
    phrase.write_text("long passphrase\n")
    phrase.chmod(0o400)
    assert signing.load_key(phrase) == hashlib.sha256(b"long passphrase").digest()
