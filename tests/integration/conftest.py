"""Fixtures for the loopback integration tests (real processes, real MAVLink bytes)."""

import pytest

from tests.support.procs import finish, fly


@pytest.fixture(scope="session")
def case2_flights(tmp_path_factory):
    """Two flights at once (clean Case II link; and 5 % loss + 20 ms jitter both ways)."""
    base = tmp_path_factory.mktemp("flights")
    clean = fly(base / "clean", 24.0)
    lossy = fly(base / "lossy", 24.0, "delay 250ms 20ms loss 5%", "delay 250ms 20ms loss 5%")
    return {"clean": (base / "clean", finish(clean, 60)), "lossy": (base / "lossy", finish(lossy, 60))}
