"""rps-sim campaign and rps-sim plot as a user runs them: the SPEC refused with file, key and
reason; the same spec gives the same table; a killed campaign resumes with only the missing
scenarios; a failing scenario is a row; the figures are written; a real Dask scheduler and worker
on 127.0.0.1 run a campaign. Tiny specs (2 s scenarios, 2-6 of them) keep it quick."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from rps_gcs.config import ConfigError
from rps_sim.campaign import chunks
from rps_sim.campaign.expr import Expr, ExprError, Tie
from rps_sim.campaign.run import CampaignDirError, run_campaign
from rps_sim.campaign.scenarios import build_scenarios
from rps_sim.campaign.spec import load_spec
from tests.support.ports import free_port

ROOT = Path(__file__).resolve().parents[2]
CASE2 = ROOT / "configs" / "case2.toml"
BIN = Path(sys.executable).parent
GRID = f"""
name = "tiny_grid"
base = "{CASE2}"
seed = 5
set = ["sim.duration_s=2"]
[[axis]]
key = "total_delay_s"
values = [0.2, 0.6]
[[axis]]
key = "delay_error_s"
values = [0.0, 0.1]
[tie]
"link.uplink_delay_s" = "total_delay_s / 2"
"link.downlink_delay_s" = "total_delay_s / 2"
"predictor.uplink_delay_s" = "(total_delay_s + delay_error_s) / 2"
"""


def write(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as c:
        yield c


def without_wall(table):
    return table.drop_columns([c for c in ("sim_wall_s",) if c in table.column_names])


# --- the spec ---------------------------------------------------------------------------------

@pytest.mark.parametrize("extra, key, reason", [
    ('bogus = 1', "bogus", "unknown key"),
    ('[[axis]]\nkey = "link.uplink_delay_s"', "axis[0].values", "a grid axis takes values"),
    ('[[axis]]\nkey = "link.uplink_delay_s"\nvalues = [0.1, 7.0]', "axis[0].values[1]",
     "link.uplink_delay_s: must lie in [0, 5], got 7.0"),
    ('[[axis]]\nkey = "link.no_such_key"\nvalues = [1.0]', "axis[0].values[0]", "link.no_such_key: unknown key"),
    ('[[axis]]\nkey = "x"\ndistribution = "uniform"\nlow = 1.0', "axis[0].high", "takes high, low"),
    ('[[axis]]\nkey = "sim.seed"\nvalues = [1, 2]', "axis[0].key", "sim.seed is set from each scenario"),
    ('[[axis]]\nkey = "x"\nvalues = [1.0]\n[tie]\n"link.uplink_delay_s" = "x + y"', 'tie."link.uplink_delay_s"',
     "unknown name 'y'"),
    ('[[axis]]\nkey = "x"\nvalues = [1.0]\n[tie]\n"link.uplink_delay_s" = "x ** 2"', 'tie."link.uplink_delay_s"',
     "unexpected '*'"),
    ('[[axis]]\nkey = "x"\nvalues = [9.0]\n[tie]\n"link.uplink_delay_s" = "x"', 'tie."link.uplink_delay_s"',
     "must lie in [0, 5]"),
    ('[plot]\niae_vmin = 0.6\niae_vmax = 0.5', "plot.iae_vmax", "must be > plot.iae_vmin (0.6), got 0.5"),
    ('[plot]\niae_max = 1.0', "plot.iae_max", "unknown key"),
])
def test_a_bad_spec_is_refused_with_the_file_the_key_and_the_reason(tmp_path, extra, key, reason):
    spec = write(tmp_path, f'base = "{CASE2}"\n{extra}\n')
    with pytest.raises(ConfigError) as err:
        load_spec(spec)
    assert err.value.file == str(spec) and err.value.key == key and reason in err.value.reason, str(err.value)


def test_a_bad_spec_exits_2_from_the_command_line(tmp_path, capsys):
    from rps_sim.cli import main

    spec = write(tmp_path, f'base = "{CASE2}"\nset = ["link.uplink_delay_s=-1"]\n')
    assert main(["campaign", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert f"{spec}: set[0]: link.uplink_delay_s: must lie in [0, 5], got -1" in capsys.readouterr().err


def test_the_spec_hash_follows_the_spec_and_the_base_case_not_the_comments(tmp_path):
    import shutil

    for name in ("case2.toml", "vehicle.toml"):
        shutil.copy(ROOT / "configs" / name, tmp_path / name)
    text = GRID.replace(f'base = "{CASE2}"', 'base = "case2.toml"')
    h = load_spec(write(tmp_path, text)).spec_hash
    assert load_spec(write(tmp_path, "# a comment\n" + text, "commented.toml")).spec_hash == h
    assert load_spec(write(tmp_path, text.replace("seed = 5", "seed = 6"), "reseeded.toml")).spec_hash != h
    (tmp_path / "case2.toml").write_text((tmp_path / "case2.toml").read_text().replace("seed = 1", "seed = 2"))
    assert load_spec(tmp_path / "spec.toml").spec_hash != h


def test_a_plot_scale_is_read_into_the_tables_metadata_and_leaves_the_hash_alone(tmp_path):
    from rps_sim.campaign.run import table_meta

    plain = load_spec(write(tmp_path, GRID))
    scaled = load_spec(write(tmp_path, GRID + "[plot]\niae_vmin = 0.5\niae_vmax = 0.6\n", "scaled.toml"))
    assert scaled.spec_hash == plain.spec_hash  # a new scale redraws the results already there
    assert table_meta(scaled)["plot"] == {"iae_vmin": 0.5, "iae_vmax": 0.6}
    assert table_meta(plain)["plot"] == {"iae_vmin": None, "iae_vmax": None}


def test_the_iae_scale_starts_at_0_and_says_its_range_unless_the_spec_sets_it():
    from rps_sim.campaign.plot import iae_scale

    sc = iae_scale([[0.507, 0.544], [np.nan, 0.52]])  # the "dramatic" map
    assert (sc.vmin, sc.vmax, sc.data_range, sc.extend) == (0.0, 0.544, (0.507, 0.544), "neither")
    assert (0.544 - 0.507) / (sc.vmax - sc.vmin) < 0.07  # 7 % of the scale: nearly one colour
    assert "scale 0 to 0.544 (0 to the largest cell)\ncells 0.507 to 0.544" in sc.label("iae_theta_rad_s")
    given = iae_scale([0.507, 0.98], vmin=0.5, vmax=0.6)
    assert (given.vmin, given.vmax, given.extend) == (0.5, 0.6, "max")  # the limit cycle overruns it
    assert "(plot.iae_vmin to plot.iae_vmax)\ncells 0.507 to 0.98" in given.label("iae_theta_rad_s")
    assert (iae_scale([0.2], vmin=0.5).extend, iae_scale([0.2], vmin=0.5).vmax) == ("min", 1.5)
    empty = iae_scale([np.nan])
    assert (empty.vmin, empty.vmax, empty.data_range) == (0.0, 1.0, None)
    assert "no finite cell" in empty.label("iae_theta_rad_s")


def test_the_status_map_has_one_fixed_colour_per_status_whatever_the_cells_hold():
    from rps_sim.campaign.plot import COLOURS, STATUSES, status_norm

    norm = status_norm()
    assert list(norm(np.arange(len(STATUSES)))) == list(range(len(STATUSES))) and len(COLOURS) == len(STATUSES)
    assert norm.vmin == -0.5 and norm.vmax == len(STATUSES) - 0.5  # not from the data: a map of only
    # "settled" cells is green, not the colour map's first and last colour


def test_tie_expressions_are_arithmetic_and_nothing_else():
    assert Expr.parse("a.b + 2 * (c - -1) / 4").evaluate({"a.b": 1, "c": 3}) == 3.0
    assert Tie.parse("delay {d * 1000}ms {j}ms loss {l}%").evaluate({"d": 0.25, "j": 30, "l": 2.5}) == \
        "delay 250ms 30ms loss 2.5%"
    for bad in ("__import__('os')", "a.__class__()", "a if b else c", "a ** 2", "a[0]", "", "(a"):
        with pytest.raises(ExprError):
            Expr.parse(bad)


def test_the_progress_is_plain_lines_with_an_eta_when_not_on_a_terminal():
    import io

    from rps_sim.campaign.progress import CampaignProgress, eta_text

    buf = io.StringIO()
    with CampaignProgress(10, 4, buf, every_s=0.0, label="c") as p:
        p.advance(3)
        p.advance(3)
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("c: 4/10 scenarios (40 %)") and lines[-1].startswith("c: 10/10 scenarios (100 %)")
    assert lines[-1].endswith("ETA 0 s") and eta_text(10.0, 2, 6) == "30 s" and eta_text(1.0, 0, 5) == "?"


# --- scenarios and seeds ----------------------------------------------------------------------

def test_scenario_seeds_are_spawned_from_the_spec_seed_by_index(tmp_path):
    mc = GRID + '[[axis]]\nkey = "uncertainty.delta_lift"\ndistribution = "uniform"\nlow = -0.1\nhigh = 0.1\n'
    a = build_scenarios(load_spec(write(tmp_path, mc)))
    b = build_scenarios(load_spec(write(tmp_path, mc, "again.toml")))
    assert a == b and len(a) == 4
    children = np.random.SeedSequence(5).spawn(len(a))
    assert [s.seed for s in a] == [int(c.generate_state(1)[0]) for c in children]
    assert all(f"sim.seed={s.seed}" in s.overrides for s in a)
    lifts = [dict(s.values)["uncertainty.delta_lift"] for s in a]
    assert len(set(lifts)) == 4 and all(-0.1 <= v <= 0.1 for v in lifts)
    assert dict(a[3].values)["predictor.uplink_delay_s"] == 0.35  # (0.6 + 0.1) / 2, a tied key


def test_the_chunk_runner_turns_a_raising_scenario_into_its_row(monkeypatch):
    def engine_that_fails_on_0_3(cfgs):
        if any(c.file.link.uplink_delay_s == 0.3 for c in cfgs):
            raise RuntimeError("boom at 0.3 s")
        return [{"status": "settled", "duration_s": c.file.sim.duration_s} for c in cfgs]

    monkeypatch.setattr(chunks, "run_batch", engine_that_fails_on_0_3)
    from rps_sim.config import load_sim_config

    items = [(i, load_sim_config(CASE2, [f"link.uplink_delay_s={d}"]), None) for i, d in enumerate((0.1, 0.3, 0.5))]
    out = chunks.run_chunk(items + [(3, None, "config: x: bad")])
    assert [o["scenario"] for o in out] == [0, 1, 2, 3]
    assert [o["error"] for o in out] == [None, "RuntimeError: boom at 0.3 s", None, "config: x: bad"]
    assert out[0]["metrics"]["status"] == "settled" and out[1]["metrics"] is None


# --- campaigns on a cluster -------------------------------------------------------------------

def test_the_same_spec_gives_the_same_table_and_the_figures(tmp_path, client):
    spec = write(tmp_path, GRID)
    s1 = run_campaign(spec, tmp_path / "a", client=client, batch_size=3)
    s2 = run_campaign(spec, tmp_path / "b", client=client, batch_size=1)
    t1, t2 = (pq.read_table(tmp_path / d / "results.parquet") for d in "ab")
    assert t1.num_rows == 4 and without_wall(t1).equals(without_wall(t2))
    assert t1.column("scenario").to_pylist() == [0, 1, 2, 3]
    assert {"total_delay_s", "delay_error_s", "link.uplink_delay_s", "status", "error", "iae_theta_rad_s",
            "uncertainty_delta_lift"} <= set(t1.column_names) and "Phi" not in t1.column_names
    assert s1["scenario_seconds_simulated"] == pytest.approx(8.0) and s1["scenarios_run"] == 4
    js = json.loads((tmp_path / "a" / "campaign.json").read_text())
    assert js["spec"]["name"] == "tiny_grid" and js["scheduler"] == str(client.scheduler.address)
    assert set(js["versions"]) == {"rps", "numpy", "scipy", "dask", "distributed", "pyarrow"} and s2["workers"] == 1

    from rps_sim.cli import main

    assert main(["plot", str(tmp_path / "a")]) == 0
    assert {p.name for p in (tmp_path / "a" / "figures").glob("*.png")} == {"heatmap_iae.png", "heatmap_status.png"}


def test_a_killed_campaign_resumes_with_only_the_missing_scenarios(tmp_path, client):
    spec = write(tmp_path, GRID.replace("values = [0.0, 0.1]", "values = [0.0, 0.05, 0.1]"))
    out = tmp_path / "out"
    first = run_campaign(spec, out, client=client, batch_size=2)
    assert first["scenarios_run"] == 6 and len(list((out / "parts").glob("part-*.parquet"))) == 3
    full = pq.read_table(out / "results.parquet")
    (out / "parts" / "part-0000002.parquet").unlink()  # the chunk in flight when it was killed
    (out / "parts" / ".part-0000004.parquet.99.tmp").write_bytes(b"half a file")  # a write cut short
    (out / "results.parquet").unlink()
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "parts").glob("part-*.parquet")}
    again = run_campaign(spec, out, client=client, batch_size=4)
    assert (again["scenarios_run"], again["scenarios_resumed"]) == (2, 4)
    assert {p.name: p.stat().st_mtime_ns for p in (out / "parts").glob("part-*.parquet") if p.name in kept} == kept
    assert without_wall(pq.read_table(out / "results.parquet")).equals(without_wall(full))
    assert run_campaign(spec, out, client=client)["scenarios_run"] == 0
    with pytest.raises(CampaignDirError, match="another spec"):
        run_campaign(write(tmp_path, GRID, "other.toml"), out, client=client)


@pytest.mark.parametrize("damage", ["truncated", "random", "empty"])
def test_a_damaged_part_is_moved_aside_and_its_scenarios_run_again(tmp_path, client, capsys, damage):
    """Issue 28: a part cut short by a full disk, overwritten or emptied used to stop every
    resume at "magic bytes not found" (exit 2) until someone deleted it by hand."""
    spec = write(tmp_path, GRID)
    out = tmp_path / "out"
    run_campaign(spec, out, client=client, batch_size=2)
    full = pq.read_table(out / "results.parquet")
    part = out / "parts" / "part-0000002.parquet"
    data = part.read_bytes()
    part.write_bytes({"truncated": data[: len(data) // 2], "random": os.urandom(len(data)), "empty": b""}[damage])
    again = run_campaign(spec, out, client=client, batch_size=2)
    assert (again["scenarios_run"], again["scenarios_resumed"]) == (2, 2)
    assert (out / "parts" / "part-0000002.parquet.damaged").is_file() and part.is_file()
    assert without_wall(pq.read_table(out / "results.parquet")).equals(without_wall(full))
    err = capsys.readouterr().err
    assert f"{part}: damaged" in err and "part-0000002.parquet.damaged" in err


def test_a_part_is_never_written_through_a_planted_symlink(tmp_path):
    from rps_sim.campaign.table import write_part

    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "part-0000000.parquet").symlink_to(victim)
    with pytest.raises(OSError, match="symbolic link"):
        write_part(tmp_path / "parts", [{"scenario": 0, "status": "settled"}])
    assert victim.read_text() == "precious\n"


def test_a_figure_is_never_written_through_a_planted_symlink(tmp_path):
    import matplotlib.pyplot as plt

    from rps_sim.figures import save_png

    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (tmp_path / "status_counts.png").symlink_to(victim)
    fig = plt.figure()
    with pytest.raises(OSError, match="symbolic link"):
        save_png(fig, tmp_path / "status_counts.png")
    plt.close(fig)
    assert victim.read_text() == "precious\n"
    save_png(plt.figure(), tmp_path / "fresh.png")
    assert (tmp_path / "fresh.png").read_bytes()[:4] == b"\x89PNG"


def test_the_spec_pin_is_never_written_through_a_planted_symlink(tmp_path, capsys):
    from rps_sim.cli import main

    spec = write(tmp_path, GRID)
    out = tmp_path / "out"
    out.mkdir()
    (out / "spec.json").symlink_to(tmp_path / "nothing-yet")  # dangling: exists() is False
    assert main(["campaign", str(spec), "--out", str(out)]) == 2
    assert "spec.json: is a symbolic link" in capsys.readouterr().err
    assert not (tmp_path / "nothing-yet").exists()


@pytest.mark.slow
def test_ctrl_c_keeps_the_finished_chunks_and_the_same_command_runs_the_rest(tmp_path, client):
    import signal

    spec = write(tmp_path, GRID.replace('"sim.duration_s=2"', '"sim.duration_s=1"').replace(
        "values = [0.2, 0.6]", "start = 0.1\nstop = 0.8\nnum = 30"))  # 60 scenarios
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "rps_sim.cli", "campaign", str(spec), "--out", str(out),
                          "--workers", "1", "--batch-size", "1"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 90
        while len(list((out / "parts").glob("part-*.parquet"))) < 2 and time.monotonic() < deadline \
                and p.poll() is None:
            time.sleep(0.1)
        os.killpg(p.pid, signal.SIGINT)  # a terminal's Ctrl-C: the whole process group, workers too
        text, _ = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)
    assert p.returncode == 130 and "Traceback" not in text and "resumes with the same command" in text, text
    kept = len(list((out / "parts").glob("part-*.parquet")))
    assert 2 <= kept < 60
    again = run_campaign(spec, out, client=client, batch_size=10)
    assert (again["scenarios_run"], again["scenarios_resumed"]) == (60 - kept, kept)
    assert pq.read_table(out / "results.parquet").column("scenario").to_pylist() == list(range(60))


def test_a_scenario_that_fails_is_a_row_with_status_error_and_the_curves_are_drawn(tmp_path, client):
    spec = write(tmp_path, f"""
name = "with_errors"
base = "{CASE2}"
seed = 3
draws = 2
set = ["sim.duration_s=2"]
[[axis]]
key = "x"
values = [1.0, 0.0]
[[axis]]
key = "uncertainty.delta_lift"
distribution = "normal"
mean = 0.0
std = 0.05
[tie]
"link.uplink_delay_s" = "0.2 / x"
""")
    s = run_campaign(spec, tmp_path / "out", client=client, batch_size=4)
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert len(rows) == 4 and s["statuses"]["error"] == 2
    assert [r["status"] == "error" for r in rows] == [False, False, True, True]
    assert all("division by zero" in r["error"] for r in rows[2:]) and rows[0]["error"] is None
    from rps_sim.campaign.plot import plot_campaign

    names = {p.name for p in plot_campaign(tmp_path / "out")}
    assert names == {"curve_iae.png", "margin_curve.png", "iae_histogram.png", "status_counts.png"}
    assert all((tmp_path / "out" / "figures" / n).stat().st_size > 5000 for n in names)


# --- the shipped campaigns --------------------------------------------------------------------

def _sim_has_netem_keys() -> bool:
    from rps_sim.config import SimConfigFile

    return "uplink_netem" in SimConfigFile.model_fields["link"].annotation.model_fields


@pytest.mark.parametrize("name, count", [("delay_vs_estimate_error", 88), ("delay_vs_lag_mismatch", 42),
                                         ("jitter_vs_loss", 50), ("case2_monte_carlo", 1000)])
def test_the_shipped_campaigns_read_and_are_sized_as_documented(name, count):
    if name == "jitter_vs_loss" and not _sim_has_netem_keys():
        pytest.skip("link.uplink_netem / link.downlink_netem are not in this branch's sim config (another helper's)")
    loaded = load_spec(ROOT / "configs" / "campaigns" / f"{name}.toml")
    assert loaded.scenario_count == count and len(build_scenarios(loaded)) == count


# --- a real scheduler and worker --------------------------------------------------------------

def _wait_for_port(port: int, procs, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if any(p.poll() is not None for p in procs):
            raise AssertionError(f"a dask process exited: {[p.returncode for p in procs]}")
        with socket.socket() as s:
            s.settimeout(1.0)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise AssertionError(f"the scheduler did not listen on 127.0.0.1:{port} within {timeout_s} s")


@pytest.mark.slow
def test_a_campaign_runs_on_a_real_dask_scheduler_and_worker(tmp_path):
    port = free_port("tcp")
    address = f"tcp://127.0.0.1:{port}"
    env = os.environ | {"DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    logs = [open(tmp_path / f"{n}.log", "w") for n in ("scheduler", "worker")]
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=logs[0], stderr=subprocess.STDOUT, env=env)]
    try:
        _wait_for_port(port, procs)
        procs.append(subprocess.Popen([str(BIN / "dask"), "worker", address, "--host", "127.0.0.1", "--nworkers", "1",
                                       "--nthreads", "1", "--no-dashboard"], stdout=logs[1], stderr=subprocess.STDOUT,
                                      env=env, cwd=tmp_path))
        from rps_sim.cli import main

        spec = write(tmp_path, GRID)
        assert main(["campaign", str(spec), "--out", str(tmp_path / "out"), "--scheduler", address,
                     "--batch-size", "2"]) == 0
        js = json.loads((tmp_path / "out" / "campaign.json").read_text())
        assert (js["scheduler"], js["workers"], js["scenarios_run"]) == (address, 1, 4)
        assert pq.read_table(tmp_path / "out" / "results.parquet").num_rows == 4
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)
        for f in logs:
            f.close()


def test_the_auto_batch_size_fills_whole_lane_groups_and_every_worker():
    from rps_sim.campaign.run import BATCH_MAX, BATCH_QUANTUM, TASKS_PER_WORKER, auto_batch_size
    from rps_sim.fast.lanes import LANES

    assert BATCH_QUANTUM == LANES
    assert auto_batch_size(1000, 2) == 64 and auto_batch_size(3, 2) == BATCH_QUANTUM
    assert auto_batch_size(10**6, 2) == BATCH_MAX
    for n, w in ((1000, 2), (400, 2), (37, 1), (5000, 4)):
        b = auto_batch_size(n, w)
        assert b % BATCH_QUANTUM == 0 and (b == BATCH_MAX or -(-n // b) <= TASKS_PER_WORKER * w)


def test_only_distributeds_cancel_race_is_kept_out_of_a_ctrl_c():
    """distributed's sync() cancel callback can read its future before it exists when Ctrl-C comes
    early; that NameError (raised in distributed/utils.py's cancel) is dropped, any other kept."""
    import logging

    from rps_sim.campaign.run import CancelRaceFilter

    def record_of(filename: str, func: str, message: str) -> logging.LogRecord:
        ns: dict = {}
        exec(compile(f"def {func}():\n    raise NameError({message!r})\n", filename, "exec"), ns)
        try:
            ns[func]()
        except NameError:
            return logging.LogRecord("tornado.application", logging.ERROR, filename, 1, "callback", None,
                                     sys.exc_info())
        raise AssertionError("unreachable")

    race = "cannot access free variable 'future' where it is not associated with a value in enclosing scope"
    keep = CancelRaceFilter().filter
    assert not keep(record_of("/venv/site-packages/distributed/utils.py", "cancel", race))
    assert keep(record_of("/venv/site-packages/distributed/utils.py", "other", race))
    assert keep(record_of("/venv/site-packages/ours/utils.py", "cancel", race))
    assert keep(record_of("/venv/site-packages/distributed/utils.py", "cancel", "name 'x' is not defined"))
    assert keep(logging.LogRecord("tornado.application", logging.ERROR, "f", 1, "plain", None, None))


# --- the cluster's edges ----------------------------------------------------------------------

@pytest.mark.slow
def test_a_local_campaign_ends_without_a_killed_worker(tmp_path):
    """The LocalCluster's workers leave within the nanny's 4 s: no "still alive ... killing"."""
    spec = write(tmp_path, GRID)
    p = subprocess.run([sys.executable, "-m", "rps_sim.cli", "campaign", str(spec), "--out", str(tmp_path / "out"),
                        "--workers", "2", "--batch-size", "1"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "4 scenarios (4 run, 0 resumed) on 2 workers (LocalCluster)" in p.stdout
    assert "still alive after" not in p.stderr and "killing" not in p.stderr, p.stderr


def test_a_stopping_worker_freezes_its_objects_out_of_the_exit_collections():
    """Why the workers exit in time: worker_setup's teardown moves the heap numba leaves to the
    permanent generation, which the interpreter's shutdown collections do not walk."""
    import gc

    from rps_sim.campaign import worker_setup

    assert gc.get_freeze_count() == 0
    try:
        worker_setup.dask_teardown(None)
        assert gc.get_freeze_count() > 1000
    finally:
        gc.unfreeze()


def test_a_dead_scheduler_is_said_at_once_and_refused_within_the_connect_timeout(tmp_path):
    port = free_port("tcp")  # nothing listens there
    address = f"tcp://127.0.0.1:{port}"
    p = subprocess.run([sys.executable, "-m", "rps_sim.cli", "campaign", str(write(tmp_path, GRID)),
                        "--out", str(tmp_path / "out"), "--scheduler", address, "--connect-timeout", "1"],
                       capture_output=True, text=True, timeout=120)
    lines = p.stderr.splitlines()
    assert p.returncode == 2, p.stderr
    assert lines[0] == f"rps-sim campaign: connecting to {address} (timeout 1 s, --connect-timeout)"
    assert lines[-1].startswith(f"rps-sim: --scheduler {address}: cannot connect within 1 s"), p.stderr
    assert "Traceback" not in p.stderr


def test_the_connect_timeout_defaults_to_10_s_and_must_be_positive(tmp_path, capsys):
    from rps_sim.campaign.run import CONNECT_WAIT_S
    from rps_sim.cli import main

    assert CONNECT_WAIT_S == 10.0
    assert main(["campaign", str(write(tmp_path, GRID)), "--out", str(tmp_path / "out"),
                 "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "0"]) == 2
    assert "--connect-timeout 0: must be > 0 seconds" in capsys.readouterr().err
