"""The fast engine's run: the surface of lockstep.SimResult (``array``, ``truth_array``, ``ticks``,
``truth``, ``config``, ``predictor``, ...) over the kernel's output rows, so metrics.compute,
the figures and the Rerun recording read it unchanged."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from rps_gcs.station import StationTick
from rps_sim.config import SimConfig
from rps_sim.fast.layout import T_NON_FINITE, T_PILOT_TARGET_RAD, T_SAMPLE_AGE_S, T_STALE, TICK_FIELDS, TRUTH_FIELDS
from rps_vehicle_emu.vehicle.model import ResolvedUncertainty
from rps_vehicle_emu.vehicle.vehicle import VehicleSample

_TICK_COL = {name: i for i, name in enumerate(TICK_FIELDS)}
_BOOL_COLS = (T_NON_FINITE, T_STALE)
_TRUTH_COL = {name: i for i, name in enumerate(TRUTH_FIELDS)}


@dataclass
class FastResult:
    config: SimConfig
    tick_rows: np.ndarray  # float64[n, 19], layout.ROW_FIELDS: StationTick's field order, the pilot's target
    truth_rows: np.ndarray  # float64[n, 12], VehicleSample's field order
    resolved_uncertainty: ResolvedUncertainty
    stopped_early: str | None
    sim_wall_s: float
    predictor: object
    link_counters: dict = field(default_factory=dict)  # SimResult's, where the link plan gives them
    measured_link: object = None  # the station's final measured LinkEstimate (horizon "measured")

    def array(self, name: str) -> np.ndarray:
        col = self.tick_rows[:, _TICK_COL[name]]
        return col.astype(bool) if _TICK_COL[name] in _BOOL_COLS else col.copy()

    def truth_array(self, name: str) -> np.ndarray:
        return self.truth_rows[:, _TRUTH_COL[name]].copy()

    @cached_property
    def ticks(self) -> list[StationTick]:
        return [StationTick(*row[:T_NON_FINITE].tolist(), bool(row[T_NON_FINITE]), float(row[T_SAMPLE_AGE_S]),
                            bool(row[T_STALE])) for row in self.tick_rows]

    @cached_property
    def truth(self) -> list[VehicleSample]:
        return [VehicleSample(*row.tolist()) for row in self.truth_rows]

    @property
    def pilot_target_rad(self) -> list[float]:
        return self.tick_rows[:, T_PILOT_TARGET_RAD].tolist()  # NaN without a pilot model
