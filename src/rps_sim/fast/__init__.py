"""The fast lockstep engine: numba kernels of the plant, the station and the loop, fed with the
numbers of the reference objects (pack.py). ``supports(cfg)`` says when it applies; ``run``
gives a SimResult-like result, ``run_batch`` the metrics of many scenarios in parallel."""

from rps_sim.fast.jit_cache import drop_stale_cache

drop_stale_cache()  # before any kernel is loaded from numba's cache (jit_cache.py says why)

from rps_sim.fast.batch import run_batch  # noqa: E402
from rps_sim.fast.single_run import run  # noqa: E402
from rps_sim.fast.support import supports  # noqa: E402

__all__ = ["run", "run_batch", "supports"]
