"""Issue 11, items 4, 6 and 9: the station's outputs never stop commanding, its event log is
bounded, and the configuration holes that ended a flight are closed."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from rps_gcs.cli import main
from rps_gcs.config import ConfigError
from rps_gcs.config.gcs import load_gcs_config
from rps_gcs.connection import parse_connection
from rps_gcs.events import EventLog
from rps_gcs.mavlink.endpoint import StatusText
from rps_gcs.tlog import TlogWriter

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
GCS = str(CONFIGS / "gcs.toml")
FULL = Path("/dev/full")  # every write fails with ENOSPC


def run_cli(*args: str) -> int:
    return main(["--config", GCS, "--duration", "0.01", *args])


@pytest.mark.parametrize("out", ["", "   "])
def test_empty_out_is_a_usage_error(out, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run_cli("--out", out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written into the cwd


def test_out_that_is_a_file_or_under_one_is_a_usage_error(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("x")
    assert run_cli("--out", str(f)) == 2
    assert run_cli("--out", str(f / "sub")) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and all(e.startswith("rps-gcs: --out") for e in err)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only mode directory")
def test_read_only_out_is_a_usage_error(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert run_cli("--out", str(ro / "flight")) == 2
    finally:
        ro.chmod(0o700)
    assert "not writable" in capsys.readouterr().err


@pytest.mark.parametrize("setting", ["predictor.T_bar_s=1e-300", "predictor.T_bar_s=1e300", "predictor.V_mps=1e-300"])
def test_predictor_values_that_break_phi_are_refused(setting, tmp_path, capsys):
    with pytest.raises(ConfigError) as exc:
        load_gcs_config(GCS, [setting])
    assert exc.value.key == setting.split("=")[0]
    assert run_cli("--out", str(tmp_path / "o"), "--set", setting) == 2


def test_a_reused_out_holds_one_run_in_its_tlog(tmp_path):
    for run in range(2):
        w = TlogWriter(tmp_path / "gcs.tlog")
        w.write(1.0 + run, [b"\xfd" + bytes([run]) * 11])
        w.close()
    data = (tmp_path / "gcs.tlog").read_bytes()
    assert len(data) == 8 + 12 and data[-1] == 1


def test_a_full_disk_fails_the_tlog_once_then_counts_what_it_drops():
    w = TlogWriter(FULL)
    with pytest.raises(OSError):
        w.write(1.0, [b"abc"])
    w.write(2.0, [b"def", b"ghi"])  # no second raise, no retry
    assert w.dropped == 3 and w.records == 0


class _Transport:
    def __init__(self):
        self.sent = []

    def sendto(self, data, addr):
        self.sent.append((data, addr))


def _process(tmp_path):
    from rps_gcs.process import GcsProcess

    cfg = load_gcs_config(GCS, [])
    proc = GcsProcess(cfg, parse_connection("udpout:127.0.0.1:9"), tmp_path, viewer="none")
    proc.transport.sock = _Transport()  # the socket UdpTransport sends through
    return proc


def _vehicle_frames():
    class Cap:
        frames = []

        def write(self, b):
            self.frames.append(bytes(b))

    cap = Cap()
    v = mavlink.MAVLink(cap, srcSystem=1, srcComponent=1)
    v.send(v.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 4))
    for k in range(20):
        v.send(v.local_position_ned_encode(1000 + 20 * k, 0, 0, 0, 240.0, 0, -10.0))
        v.send(v.highres_imu_encode((1000 + 20 * k) * 1000, 0, 0, -9.80665, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    return cap.frames


def test_a_full_disk_does_not_stop_commanding(tmp_path):
    proc = _process(tmp_path)
    try:
        proc.outputs.tlog.close()
        proc.outputs.tlog = TlogWriter(FULL)
        for fr in _vehicle_frames():  # telemetry is still processed (the rx tlog write fails first)
            proc.on_datagram(fr, ("127.0.0.1", 14550))
        assert proc.intake.asm.paired == 20 and proc.record.sample_count >= 1
        for k in range(5):
            proc.ep.heartbeat(float(k))
            proc._send()
        assert len(proc.transport.sock.sent) >= 5  # sent although the tlog write failed
        assert proc.outputs.errors == {"gcs.tlog": 1}
        failed = [e for e in proc.outputs.events if "gcs.tlog" in e["text"]]
        assert len(failed) == 1 and failed[0]["level"] == "ERROR"
        s = proc.summary()
        assert s["output_errors"] == {"gcs.tlog": 1} and s["tlog_frames_dropped"] > 40
    finally:
        proc.outputs.display.close()


def test_summary_is_written_atomically(tmp_path):
    from rps_gcs.shell.outputs import write_json_atomic

    path = tmp_path / "summary.json"
    write_json_atomic(path, {"a": 1})
    assert json.loads(path.read_text()) == {"a": 1} and not (tmp_path / "summary.json.tmp").exists()
    (tmp_path / "summary.json.tmp").mkdir()  # the temporary file cannot be created: the old file stays
    with pytest.raises(OSError):
        write_json_atomic(path, {"a": 2})
    assert json.loads(path.read_text()) == {"a": 1}


def test_the_summary_goes_into_space_reserved_at_the_start(tmp_path):
    from rps_gcs.shell.outputs import reserve_space, write_json_atomic

    tmp = tmp_path / "summary.json.tmp"
    assert reserve_space(tmp, 64 << 10) and tmp.stat().st_blocks * 512 >= 64 << 10
    write_json_atomic(tmp_path / "summary.json", {"b": [1, 2]})
    assert json.loads((tmp_path / "summary.json").read_text()) == {"b": [1, 2]} and not tmp.exists()


def test_event_log_coalesces_repeats_and_keeps_the_beginning_and_the_end():
    entries = []
    log = EventLog(entries, cap=50, head=10, repeat_s=5.0)
    for k in range(1000):
        log.add(k * 0.001, "same thing", "WARN")
    assert len(entries) == 1 and entries[0]["repeats"] == 999
    for k in range(500):
        log.add(10.0 + k, f"distinct {k}", "INFO")
    assert len(entries) == 50 and log.dropped == 451
    assert entries[1]["text"] == "distinct 0" and entries[-1]["text"] == "distinct 499"


def test_a_statustext_flood_leaves_the_station_events_bounded(tmp_path):
    proc = _process(tmp_path)
    try:
        for k in range(20_000):  # what 57 000 refused PARAM_SETs sent back, per parameter name
            proc.intake.handle(0.0, StatusText(0.0, 4, f"SR_{k % 17}_HZ: only the GCS may set parameters"))
        assert len(proc.outputs.events) <= 1000
        assert len(json.dumps(proc.summary())) < 300_000
    finally:
        proc.outputs.display.close()
