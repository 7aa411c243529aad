"""A Dask preload for the LocalCluster's worker processes: they ignore SIGINT.

A Ctrl-C on a terminal reaches the whole foreground process group, the spawned workers too;
left to themselves they die with a traceback each while the campaign shuts them down anyway.
The campaign's own process handles the interrupt (the finished chunks are kept) and closes the
cluster."""

from __future__ import annotations

import signal


def dask_setup(worker) -> None:  # noqa: ARG001 - the preload hook's signature
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread of its process: nothing to do there
        pass
