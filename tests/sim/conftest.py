import pytest


@pytest.fixture(scope="session", autouse=True)
def _fast_engine_compiled(numba_warm):
    """Most files here run the fast engine: they start once its background compile is done."""
