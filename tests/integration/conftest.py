"""Fixtures for the loopback integration tests (real processes, real MAVLink bytes)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from procs import _case2_flights


@pytest.fixture(scope="session")
def case2_flights(tmp_path_factory):
    """Two flights at once (clean Case II link; and 5 % loss + 20 ms jitter both ways)."""
    return _case2_flights(tmp_path_factory)
