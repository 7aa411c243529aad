"""The ArduPlane SITL flights' runner and skip marks, shared by the SITL test modules: one flight
is harness.py (beside this file) in a private network namespace, its result.json read back."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

BIN, DEFAULTS = os.environ.get("ARDUPLANE_BIN", ""), os.environ.get("ARDUPLANE_DEFAULTS", "")
ARDUPLANE_MARKS = [
    pytest.mark.sitl,
    pytest.mark.skipif(not (os.path.isfile(BIN) and os.path.isfile(DEFAULTS)),
                       reason="ArduPlane SITL not built: set ARDUPLANE_BIN and ARDUPLANE_DEFAULTS "
                              "(../shared/sitl/README.md, `make test-sitl`)"),
    pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() != 0,
                       reason="SITL binds 0.0.0.0: the flights need root for a private network namespace"),
    pytest.mark.timeout(600),
]


def flight(out: Path, scenario: str, one_way_ms: int = 250, *args: str) -> dict:
    cmd = [sys.executable, str(HERE / "harness.py"), "--scenario", scenario, "--one-way-ms", str(one_way_ms),
           "--out", str(out), *args]
    subprocess.run(cmd, timeout=540, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    r = json.loads((out / "result.json").read_text())
    assert "error" not in r, r.get("error")
    return r
