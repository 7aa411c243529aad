"""A Dask preload for the LocalCluster's worker processes: they ignore SIGINT, and they exit
quickly when the cluster closes them.

A Ctrl-C on a terminal reaches the whole foreground process group, the spawned workers too;
left to themselves they die with a traceback each while the campaign shuts them down anyway.
The campaign's own process handles the interrupt (the finished chunks are kept) and closes the
cluster.

The exit: a nanny gives its worker process 4 s (its close timeout, 5 s, times 0.8; not a
setting) to end after the worker has closed, then kills it with "Worker process still alive
after 4.0 seconds, killing". A spawned worker ends through the interpreter's full shutdown, and
its garbage collections walk every object numba and the fast engine leave behind, pass after
pass: on a busy machine that outlasts the 4 s (docs/campaigns.md, Closing the local cluster).
``gc.freeze()`` in ``dask_teardown`` (Dask calls it as the worker stops) moves them to the
permanent generation, which those collections skip; what the closing worker still allocates is
collected as usual."""

from __future__ import annotations

import gc
import signal


def dask_setup(worker) -> None:  # noqa: ARG001 - the preload hook's signature
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread of its process: nothing to do there
        pass


def dask_teardown(worker) -> None:  # noqa: ARG001 - the preload hook's signature
    gc.freeze()
