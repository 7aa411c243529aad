"""`pip install .` without the [sim] / [campaign] extras gives a working station and emulator:
every module of rps_gcs and rps_vehicle_emu imports, and their tools run, in a process where
numba, dask, matplotlib and rps_sim cannot be imported; rps-sim says which extra it misses."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
BLOCKED = ("numba", "llvmlite", "dask", "distributed", "matplotlib")

# the import system's finders, each blind to the extras, as a venv without them would be
BLOCKER = textwrap.dedent(f"""
    import sys
    BLOCKED = {BLOCKED!r}
    class WithoutExtras:
        def __init__(self, finder):
            self.finder = finder
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in BLOCKED or not hasattr(self.finder, "find_spec"):
                return None
            return self.finder.find_spec(name, path, target)
        def __getattr__(self, attr):
            return getattr(self.finder, attr)
    sys.meta_path[:] = [WithoutExtras(f) for f in sys.meta_path]
""")


def _run(code: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCKER + textwrap.dedent(code), *args], capture_output=True,
                          text=True, timeout=timeout)


def test_every_station_and_emulator_module_imports_without_the_extras():
    names = sorted(".".join(p.relative_to(SRC).with_suffix("").parts).removesuffix(".__init__")
                   for pkg in ("rps_gcs", "rps_vehicle_emu") for p in (SRC / pkg).rglob("*.py")
                   if p.name != "__main__.py")
    assert len(names) > 50
    r = _run("""
        import importlib, sys
        failed = []
        for name in sys.argv[1:]:
            try:
                importlib.import_module(name)
            except ModuleNotFoundError as exc:
                failed.append(f"{name}: {exc}")
        assert not [m for m in sys.modules if m.split(".")[0] in BLOCKED + ("rps_sim",)], "an extra was imported"
        print("\\n".join(failed))
    """, *names)
    assert r.returncode == 0, r.stderr
    # jsbsim is its own optional extra, imported lazily by the modules that need it
    assert [line for line in r.stdout.splitlines() if line and "jsbsim" not in line] == []


def test_the_station_emulator_and_simulator_tools_run_without_the_extras(tmp_path):
    r = _run("""
        import sys
        from rps_gcs.cli import main as gcs
        from rps_vehicle_emu.emu.cli import main as emu
        for tool in (gcs, emu):
            try:
                tool(["--help"])
            except SystemExit as exc:
                assert exc.code == 0, exc.code
        from rps_sim.cli import main as sim
        out = sys.argv[1]
        assert sim(["--out", out, "--no-rrd", "--set", "sim.duration_s=2", "case2.toml"]) == 0
        assert sim(["campaign", "campaigns/case2_monte_carlo.toml", "--out", out + "/c"]) == 2
    """, str(tmp_path / "out"), timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "rps-sim: the reference engine: numba is not installed (pip install 'rps[sim]'" in r.stderr
    assert "rps-sim: no figures: matplotlib not installed (pip install 'rps[sim]')" in r.stderr
    assert "campaign: dask, distributed not installed (pip install 'rps[campaign]')" in r.stderr
    assert (tmp_path / "out" / "metrics.json").is_file()
