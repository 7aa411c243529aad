"""What the tests share, and what bench/'s measurements take from them: the one launcher of our
processes (``procs``), the one free-port helper (``ports``), the busy-host report (``busy_host``)
and the flights, links and inputs more than one place flies or sends.

Imported as ``tests.support.<module>``: pytest puts the repository root on ``sys.path``
(``pythonpath`` in pyproject.toml), and a bench script imports ``bench/_repo.py`` first, which does
the same for ``python bench/<script>.py``. Nothing here is a test; no test module is imported by
anything but pytest.
"""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
