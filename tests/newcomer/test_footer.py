"""The station's recording gets its footer when the run ends (rps_gcs.display.footer)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent


def _recording(path: Path) -> None:
    from rps_gcs.display.rerun_display import Display

    with Display(path, write_footer=False) as d:
        for k in range(50):
            d.log_scalars(k * 0.02, {"fpa/ref": float(k)})


@pytest.mark.skipif(not (BIN / "rerun").exists(), reason="no rerun CLI beside this Python")
def test_a_footerless_recording_passes_verify_after_add_footer_with_the_same_content(tmp_path):
    from rps_gcs.display.footer import add_footer
    from rps_gcs.display.rerun_display import read_series

    rrd = tmp_path / "run.rrd"
    _recording(rrd)
    verify = [str(BIN / "rerun"), "rrd", "verify", str(rrd)]
    assert subprocess.run(verify, capture_output=True).returncode != 0  # no footer yet
    before = read_series(rrd, "fpa/ref")
    assert add_footer(rrd, str(BIN / "rerun")) is None
    assert subprocess.run(verify, capture_output=True).returncode == 0
    assert [p.name for p in tmp_path.iterdir()] == ["run.rrd"]  # no run.backup.rrd, no work directory
    after = read_series(rrd, "fpa/ref")
    assert (before[1] == after[1]).all() and len(after[1]) == 50


def test_a_failed_rewrite_leaves_the_recording_as_it_was(tmp_path):
    from rps_gcs.display.footer import add_footer

    rrd = tmp_path / "run.rrd"
    _recording(rrd)
    data = rrd.read_bytes()
    why = add_footer(rrd, str(tmp_path / "no-such-rerun"))
    assert why is not None and "rerun rrd migrate" in why
    assert rrd.read_bytes() == data
    assert [p.name for p in tmp_path.iterdir()] == ["run.rrd"]


def _fake_rerun(tmp_path: Path, script: str) -> str:
    exe = tmp_path / "bin" / "rerun"
    exe.parent.mkdir()
    exe.write_text("#!/bin/sh\n" + script)
    exe.chmod(0o755)
    return str(exe)


@pytest.mark.parametrize("script, said", [
    (': > "$3"\nexit 1\n', "exited 1"),  # a rewrite that dies half way through its output
    ('echo "Ignoring migration of $3: already exists" >&2\nexit 0\n', "did not rewrite it"),  # a skip, exit 0
])
def test_the_recording_is_whole_whatever_the_rewrite_does(tmp_path, script, said):
    """The rewrite works on a copy beside the file: run.rrd is never the half-written one, and a
    migrate that skips its file (it does, exit 0, when a backup exists) is not taken for done."""
    from rps_gcs.display.footer import add_footer

    out = tmp_path / "out"
    out.mkdir()
    rrd = out / "run.rrd"
    _recording(rrd)
    data = rrd.read_bytes()
    why = add_footer(rrd, _fake_rerun(tmp_path, script))
    assert why is not None and said in why
    assert rrd.read_bytes() == data and [p.name for p in out.iterdir()] == ["run.rrd"]


@pytest.mark.skipif(not (BIN / "rerun").exists(), reason="no rerun CLI beside this Python")
def test_a_rewrite_killed_in_an_earlier_run_does_not_stop_this_one(tmp_path):
    from rps_gcs.display.footer import add_footer

    rrd = tmp_path / "run.rrd"
    _recording(rrd)
    stale = tmp_path / ".run.rrd.footer-earlier"
    stale.mkdir()
    (stale / "run.backup.rrd").write_bytes(b"an earlier run's copy")
    assert add_footer(rrd, str(BIN / "rerun")) is None
    assert subprocess.run([str(BIN / "rerun"), "rrd", "verify", str(rrd)], capture_output=True).returncode == 0
    assert [p.name for p in tmp_path.iterdir()] == ["run.rrd"]
