"""An ardupilot adapter with ArduPlane SITL's limits read (plane.parm), and a vehicle view to feed
it: shared by the adapter tests (thrust and safety, roll-out)."""

from __future__ import annotations

from rps_gcs.adapters import VehicleView, make_adapter
from rps_gcs.adapters.ardupilot import ArduPilotAdapter
from rps_gcs.config.gcs import AdapterConfig

SITL_PARAMS = {"PTCH_LIM_MAX_DEG": 25.0, "PTCH_LIM_MIN_DEG": -20.0, "ROLL_LIMIT_DEG": 65.0, "AIRSPEED_MIN": 10.0,
               "AIRSPEED_CRUISE": 22.0, "TRIM_THROTTLE": 50.0, "THR_MAX": 100.0}


def view(pitch=0.05, airspeed=22.0, gamma=0.0, roll=0.0):
    return VehicleView(1, 1, 22.0, gamma, pitch, roll, airspeed)


def adapter(rolled_out: bool = True, **kw) -> ArduPilotAdapter:
    """The SITL limits read; ``rolled_out``: past the roll-out after engaging (tests/adapters/test_roll_out.py)."""
    ad = make_adapter("ardupilot", AdapterConfig(**kw))
    for name, value in SITL_PARAMS.items():
        ad.apply_param(name, value)
    ad.flying_pitch = rolled_out
    return ad
