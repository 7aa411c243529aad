"""The fast lockstep engine: numba kernels of the plant, the station and the loop, fed with the
numbers of the reference objects (pack.py). ``supports(cfg)`` says when it applies; ``run``
gives a SimResult-like result, ``run_batch`` the metrics of many scenarios in parallel."""

from rps_vehicle_emu.sim.fast.batch import run_batch
from rps_vehicle_emu.sim.fast.engine import run
from rps_vehicle_emu.sim.fast.support import supports

__all__ = ["run", "run_batch", "supports"]
