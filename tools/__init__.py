"""The scripts make runs and the tests run that measure nothing (bench/ holds the measurements):
the packaged configs' sync, the package graph of docs/architecture.md, the numba warm-up the test
session starts, the docs' screenshots. Each runs from the repository root as
``python -m tools.<name>``; the tests import them as ``tools.<name>`` (``pythonpath`` in
pyproject.toml)."""
