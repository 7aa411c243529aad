"""The repository root on sys.path, for ``python bench/<script>.py``.

Python puts the script's folder (bench/) on sys.path, not the repository root, so a measurement
that flies our processes imports this module first and then takes the launcher and the shared
flights from the tests' support package (``tests.support.procs`` ...) and the scripts make runs from
``tools``, as pytest imports them (``pythonpath`` in pyproject.toml). Bench scripts never import
test modules, and no test imports a bench script."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
