"""The closed loop in lockstep: one integer plant-step clock drives vehicle, links and station.

Order within an instant t: the vehicle is sampled and the sample enters the downlink; the
station (on a control tick) takes what the downlink delivers by t, computes and sends its
command into the uplink; the uplink delivers what is due by t to the vehicle; the plant
advances one step with that command held.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from rps_gcs.pilot.model import ModelPilot
from rps_gcs.pilot.reference import raw_command
from rps_gcs.session.pilot_seat import model_pilot
from rps_gcs.station import Station, StationTick, Telemetry
from rps_sim.config import SimConfig
from rps_sim.links import link_plan
from rps_sim.measured_link import MeasuredIntake
from rps_sim.schedule import LinkSchedule, ScheduleReader
from rps_vehicle_emu.vehicle.first_order import FirstOrderVehicle
from rps_vehicle_emu.vehicle.model import ResolvedUncertainty
from rps_vehicle_emu.vehicle.trim import trim
from rps_vehicle_emu.vehicle.vehicle import Vehicle, VehicleSample

ENVELOPE = {"gamma_rad": 1.2, "alpha_rad": 0.6, "n_y_g": 12.0, "V_min_mps": 120.0, "V_max_mps": 400.0}


@dataclass
class SimResult:
    config: SimConfig
    ticks: list[StationTick]
    truth: list[VehicleSample]  # the vehicle at each control tick (no delay)
    resolved_uncertainty: ResolvedUncertainty
    stopped_early: str | None
    sim_wall_s: float
    predictor: object
    pilot_target_rad: list[float] = field(default_factory=list)  # the pilot model's task, per tick
    link_counters: dict = field(default_factory=dict)  # links.LinkPlan.counters
    measured_link: object = None  # the station's final measured LinkEstimate (horizon "measured")

    def array(self, name: str) -> np.ndarray:
        return np.array([getattr(k, name) for k in self.ticks])

    def truth_array(self, name: str) -> np.ndarray:
        return np.array([getattr(s, name) for s in self.truth])


def left_envelope(s: VehicleSample, speed_band_mps: tuple[float, float] = (ENVELOPE["V_min_mps"],
                                                                            ENVELOPE["V_max_mps"])) -> str | None:
    if not all(math.isfinite(v) for v in (s.V_mps, s.alpha_rad, s.gamma_rad, s.n_y_g)):
        return "nan"
    if abs(s.gamma_rad) > ENVELOPE["gamma_rad"] or abs(s.alpha_rad) > ENVELOPE["alpha_rad"]:
        return "envelope"
    if abs(s.n_y_g) > ENVELOPE["n_y_g"] or not speed_band_mps[0] < s.V_mps < speed_band_mps[1]:
        return "envelope"
    return None


def station_step(station: Station, pilot: ModelPilot | None, direct: bool, t: float, profile,
                 last: StationTick | None, measured=None) -> tuple[StationTick, float]:
    """One station tick with the pilot in the loop: the pilot model looks at what the last
    tick displayed. Returns the tick and the pilot's target (NaN without a pilot model).
    ``measured``: the station's measured LinkEstimate (used with horizon "measured")."""
    if pilot is None:
        return station.tick(t, measured=measured), float("nan")
    target = pilot.target.x_c
    shown_d = last.theta_delayed_rad if last is not None else 0.0
    shown_q = last.theta_pred_rad if last is not None else 0.0
    out = pilot.step(raw_command(profile, t), shown_d, shown_q)
    if direct:
        return station.tick(t, u_pilot_g=out, measured=measured), target
    return station.tick(t, raw_rad=out, measured=measured), target


def speed_band_mps(cfg: SimConfig) -> tuple[float, float]:
    """ENVELOPE's speeds (set for the paper's 246 m/s) for our models; a JSBSim aircraft trimmed
    elsewhere gets the same band scaled to its trim speed."""
    lo, hi = ENVELOPE["V_min_mps"], ENVELOPE["V_max_mps"]
    if cfg.file.vehicle.model != "jsbsim":
        return lo, hi
    k = cfg.initial.V_mps / 246.0
    return lo * k, hi * k


def build_vehicle(cfg: SimConfig, unc: ResolvedUncertainty):
    """The plant ``vehicle.model`` names, trimmed at its initial condition."""
    f, af = cfg.file, cfg.airframe
    if f.vehicle.model == "jsbsim":
        from rps_vehicle_emu.vehicle.jsbsim_vehicle import JsbsimVehicle  # the optional extra [jsbsim]

        return JsbsimVehicle(f.vehicle.jsbsim, unc, f.sim.plant_rate_hz)
    if f.vehicle.model == "first_order":
        return FirstOrderVehicle(f.vehicle.first_order_T_s, af.initial.V_mps, af.initial.H_m, unc,
                                 f.sim.plant_rate_hz)
    tr = trim(af.params, unc, af.initial.V_mps, af.initial.H_m, af.initial.gamma_rad)
    return Vehicle(af.params, unc, tr, f.sim.plant_rate_hz)


def link_schedules(cfg: SimConfig, dt_s: float) -> tuple[LinkSchedule, LinkSchedule]:
    """(uplink, downlink) deliveries of a whole run: one command per control tick up, one
    sample every telemetry period down, sent at plant steps k (t = k * dt), through the
    configured links with the TIMESYNC traffic between them (sim.links.link_plan)."""
    plan = link_plan(cfg, dt_s)
    return plan.uplink, plan.downlink


def deliver_telemetry(station: Station, intake: MeasuredIntake | None, t: float, due, sent) -> None:
    """The samples the downlink delivers by ``t``: perfectly stamped (known horizon), or
    stamped through the simulated TIMESYNC exchange (measured horizon)."""
    if intake is not None:
        intake.take(t, [(t_arr, sent[i]) for t_arr, i in due])
        return
    for t_arr, i in due:
        s = sent[i]
        station.ingest(Telemetry(s.t_s, t_arr, s.gamma_rad, s.n_y_g))


def run(cfg: SimConfig) -> SimResult:
    f = cfg.file
    rng = np.random.default_rng(f.sim.seed)
    unc = ResolvedUncertainty.resolve(f.uncertainty, rng)
    vehicle = build_vehicle(cfg, unc)
    band = speed_band_mps(cfg)
    station = Station(f.controller, f.predictor, f.reference, f.station.control_rate_hz,
                      cfg.predictor_uplink_s, cfg.predictor_downlink_s)
    dt = vehicle.dt_s
    plan = link_plan(cfg, dt)
    uplink, downlink = ScheduleReader(plan.uplink), ScheduleReader(plan.downlink)
    intake = (MeasuredIntake(station, plan.timesync, f.sim.telemetry_rate_hz)
              if f.predictor.horizon == "measured" else None)
    steps_per_tick = round(f.sim.plant_rate_hz / f.station.control_rate_hz)
    steps_per_tm = f.sim.plant_rate_hz // f.sim.telemetry_rate_hz
    n_steps = round(f.sim.duration_s * f.sim.plant_rate_hz)
    lo, hi = cfg.limits.n_yc_min_g, cfg.limits.n_yc_max_g
    pilot = model_pilot(f)
    direct = f.controller.kind == "direct"
    targets: list[float] = []
    ticks: list[StationTick] = []
    truth: list[VehicleSample] = []
    sent: list[VehicleSample] = []  # telemetry by send index
    stopped = None
    wall0 = time.perf_counter()
    for k in range(n_steps + 1):
        t = k * dt
        if k % steps_per_tm == 0:
            sent.append(vehicle.sample())
        if k % steps_per_tick == 0:
            deliver_telemetry(station, intake, t, downlink.due(t), sent)
            tick, target = station_step(station, pilot, direct, t, f.reference.profile, ticks[-1] if ticks else None,
                                        intake.estimate if intake is not None else None)
            targets.append(target)
            ticks.append(tick)
            s = vehicle.sample()
            truth.append(s)
            stopped = left_envelope(s, band)
            if stopped:
                break
        for _, j in uplink.due(t):
            vehicle.command(min(max(1.0 + ticks[j].u_g, lo), hi))
        if k < n_steps:
            vehicle.advance(1)
    wall = time.perf_counter() - wall0
    return SimResult(cfg, ticks, truth, unc, stopped, wall, station.predictor, targets, plan.counters,
                     intake.estimate if intake is not None else None)
