"""Every number the kernels use, read from the reference objects lockstep.run builds: the trimmed
Vehicle (or FirstOrderVehicle), the Station (its LinearModel, Predictor Phi/Theta/StepCache/
RunCache, Prefilter and preview matrices, Spasm/Lqr/Dsmc gains), the envelope and the link
schedules. Nothing is re-derived: the live station's numbers are the numbers simulated.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from rps_gcs.session.pilot_seat import model_pilot
from rps_gcs.station import Station
from rps_vehicle_emu.link.delay import EPS_S
from rps_sim import lockstep
from rps_sim.config import SimConfig
import rps_sim.fast.layout as L
from rps_sim.fast.history import empty_tables
from rps_sim.fast.laws import flatten
from rps_sim.fast.measured import MeasuredLink, measured_link
from rps_sim.links import link_plan
from rps_sim.schedule import LinkSchedule
from rps_vehicle_emu.vehicle.first_order import FirstOrderVehicle
from rps_vehicle_emu.vehicle.model import CD_TERMS, CL_TERMS, CM_TERMS, ResolvedUncertainty, scaled_aero
from rps_gcs.constants import G_MPS2

_TABLES: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}  # by model and control period
_STATIONS: dict[tuple, tuple] = {}  # by the station's config (_station_part)
FIXED_LINK_FIELDS = {"uplink_delay_s", "downlink_delay_s"}
NETEM_FIELDS = {"uplink_netem", "downlink_netem"}  # netem specs (sim [link]): a fixed delay when both are None
INERT_WHEN_FIXED = {"timesync_hz"}  # TIMESYNC packets share a FIFO fixed delay without moving the data's times


@dataclass
class PackedRun:
    """One run's inputs, ready for the kernel."""

    cfg: SimConfig
    P: np.ndarray  # float64[N_PARAMS]
    up: LinkSchedule
    down: LinkSchedule
    tables: tuple[np.ndarray, np.ndarray, np.ndarray]  # run_pow, run_w, step_tab
    station: Station
    unc: ResolvedUncertainty
    n_ticks: int
    link_counters: dict  # as lockstep's links.LinkPlan.counters
    measured: MeasuredLink | None = None  # the measured horizon's link, per delivery and per tick


def _plant_nonlinear(P: np.ndarray, v) -> None:
    p, unc, ref = v.params, v.uncertainty, v.trim.speed_ref
    a = scaled_aero(p.aero, unc)
    af, atm, cas, sh = p.airframe, p.atmosphere, p.cas, p.speed_hold
    P[L.M_KG:L.G + 1] = af.mass_kg, af.wing_area_m2, af.mean_chord_m, af.iyy_kgm2, G_MPS2
    P[L.MG] = af.mass_kg * G_MPS2
    P[L.RHO0:L.GR + 1] = atm.rho0_kgpm3, atm.h0_m, atm.scale_height_m, atm.sea_level_temp_k, atm.lapse_rate_kpm, \
        1.4 * 287.053
    P[L.K_NY:L.DE_LIM + 1] = cas.k_ny, cas.k_alpha, cas.k_q, af.elevator_limit_rad
    P[L.DVA:L.DNW + 1] = [value for pair in unc.d for value in pair]
    P[L.USE_D], P[L.HOLD] = float(unc.enabled), float(sh.enabled)
    P[L.KP:L.FMAX + 1] = sh.kp_per_s, sh.ki_per_s2, sh.engine_lag_s, sh.thrust_max_n
    P[L.V_REF:L.SIN_G_TRIM + 1] = ref.v_ref_mps, ref.thrust_trim_n, math.sin(ref.gamma_trim_rad)
    P[L.CL0:L.CM_MADE + 1] = [getattr(a, n) for n in CL_TERMS + CD_TERMS + CM_TERMS]
    P[L.X0:L.X0 + 8] = v.x
    P[L.N_YC0], P[L.PLANT_KIND] = v.n_yc_g, L.PLANT_NONLINEAR


def _plant_first_order(P: np.ndarray, v: FirstOrderVehicle) -> None:
    amp, w = v.uncertainty.d[2] if v.uncertainty.enabled else (0.0, 0.0)
    P[L.G] = G_MPS2
    P[L.FO_T:L.FO_W + 1] = v.T_s, v.V_mps, v.H0_m, amp, w
    P[L.X0:L.X0 + 3] = v.gamma, v.n_y, v.H
    P[L.N_YC0], P[L.PLANT_KIND] = v.n_yc_g, L.PLANT_FIRST_ORDER


def _loop(P: np.ndarray, cfg: SimConfig, dt: float) -> None:
    f, env = cfg.file, lockstep.ENVELOPE
    P[L.DT] = dt
    P[L.N_STEPS] = round(f.sim.duration_s * f.sim.plant_rate_hz)
    P[L.SPT] = round(f.sim.plant_rate_hz / f.station.control_rate_hz)
    P[L.SPTM] = f.sim.plant_rate_hz // f.sim.telemetry_rate_hz
    P[L.VEH_LO], P[L.VEH_HI] = cfg.limits.n_yc_min_g, cfg.limits.n_yc_max_g
    P[L.V_MIN], P[L.V_MAX] = lockstep.speed_band_mps(cfg)
    P[L.ENV_GAMMA], P[L.ENV_ALPHA], P[L.ENV_NY], P[L.EPS] = env["gamma_rad"], env["alpha_rad"], env["n_y_g"], EPS_S


def _block(P: np.ndarray, name: str, value: tuple) -> None:
    """A law's gains (a NamedTuple of its type) into its block of P."""
    start, nt = L.PARAMS.blocks[name]
    assert isinstance(value, nt), (name, type(value))
    flat = flatten(value)
    P[start:start + len(flat)] = flat


def _predictor(P: np.ndarray, st: Station) -> None:
    pr, m, pf = st.predictor, st.model, st.prefilter
    P[L.CTRL_DT] = st.dt_s
    P[L.PRED_KIND] = {"paper": L.PRED_PAPER, "history": L.PRED_HISTORY, "none": L.PRED_NONE,
                      "smith": L.PRED_SMITH, "filtered_smith": L.PRED_SMITH, "paper_implicit": L.PRED_IMPLICIT}[pr.kind]
    P[L.UPLINK_S], P[L.DOWNLINK_S], P[L.VEH_DELAY] = st.uplink_s, st.downlink_s, st.vehicle_delay_s
    P[L.PRED_HORIZON], P[L.PRED_UPLINK] = pr.horizon_s, pr.uplink_s
    P[L.MEASURED], P[L.MAX_HORIZON] = float(st.measured_horizon), st.max_horizon_s
    if pr.kind in ("smith", "filtered_smith"):
        _block(P, "smith", pr.gains)
        _block(P, "smith_init", pr.state)
        P[L.SM_KEEP] = pr.keep_s
    elif pr.kind == "paper_implicit":
        _block(P, "paper", pr.step)
    else:
        _block(P, "paper", pr.paper_step)
    P[L.A00:L.A11 + 1] = m.A.ravel()
    P[L.B0:L.B1 + 1] = m.B
    _block(P, "prefilter", pf.gains)
    _block(P, "preview", pf.preview_gains(st.uplink_s + st.vehicle_delay_s))  # the known horizon's
    P[L.PREVIEW] = 0.0 if st.ref_cfg.preview == "hold" else 1.0
    _block(P, "profile", st.profile)
    P[L.HIST_KEEP] = st.history.keep_s
    P[L.AIMS_KEEP] = st.aims.keep_s
    P[L.RUN_KEY] = round(st.dt_s * 1e6)
    P[L.STEP_QUANTUM] = pr.step_cache.quantum_s if pr.kind != "paper_implicit" else 0.0  # it keeps none


def _controller(P: np.ndarray, st: Station) -> None:
    c = st.ctrl_cfg
    P[L.CTRL_KIND] = {"spasm": L.CTRL_SPASM, "lqr": L.CTRL_LQR, "dsmc": L.CTRL_DSMC, "direct": L.CTRL_DIRECT}[c.kind]
    P[L.U_LO], P[L.U_HI] = c.n_yc_min_g, c.n_yc_max_g
    _block(P, "direct", st.direct)
    if st.spasm is not None:
        _block(P, "spasm", st.spasm.gains)
        _block(P, "spasm_init", st.spasm.state)
    if st.lqr is not None:
        _block(P, "lqr", st.lqr.gains)
    if st.dsmc is not None:
        _block(P, "dsmc", st.dsmc.gains)


def _pilot(P: np.ndarray, f) -> None:
    """The pilot model lockstep.run flies (session.pilot_seat.model_pilot) when pilot.source is
    "model": its gains, its initial state and its task's prefilter step (its prefilter starts at
    rest at 0, as the station state S does)."""
    pilot = model_pilot(f)
    if pilot is None:
        P[L.PILOT_KIND] = L.PILOT_NONE
        return
    P[L.PILOT_KIND] = L.PILOT_NYC if f.controller.kind == "direct" else L.PILOT_GAMMA
    _block(P, "pilot", pilot.core.gains)
    _block(P, "pilot_init", pilot.core.state)
    _block(P, "pilot_target", pilot.target.gains.step)


def tables(st: Station) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The history predictor's RunCache values for the control period (Phi^n, weights) and its
    StepCache entry for one full period (other single steps: history.transition's closed form);
    memoised by model and period (pure functions of them)."""
    pr = st.predictor
    if pr.kind not in ("history", "smith", "filtered_smith"):  # the ones that propagate
        return empty_tables()
    m = st.model
    steps = pr.step_cache
    key = (m.A.tobytes(), m.B.tobytes(), st.dt_s, st.history.keep_s, steps.quantum_s)
    got = _TABLES.get(key)  # run_batch's threads share the memo: read once, never after a clear
    if got is None:
        n_max = int(st.history.keep_s / st.dt_s) + 80  # the longest run the pruned history can hold
        powers, w_rev = pr.run_cache.table(st.dt_s, n_max)
        step_key = round(st.dt_s / steps.quantum_s)
        step = [float(step_key), *steps.get(step_key * steps.quantum_s)]
        got = _TABLES[key] = (np.array(powers), np.array(w_rev), np.array([step], dtype=np.float64))
    return got


def _station_part(cfg: SimConfig) -> tuple[np.ndarray, Station, tuple]:
    """(P with the station's numbers, the pilot model's included, the Station read, its tables),
    memoised by what they are built from: a batch of scenarios that differ in seed or plant builds
    one Station (each build costs a few scipy expm calls, ~10 ms each when OpenBLAS threads meet a
    loaded machine)."""
    f = cfg.file
    key = (f.controller.model_dump_json(), f.predictor.model_dump_json(), f.reference.model_dump_json(),
           f.pilot.model_dump_json(), f.station.control_rate_hz, cfg.predictor_uplink_s, cfg.predictor_downlink_s)
    got = _STATIONS.get(key)  # as in tables(): one read, the value kept
    if got is None:
        station = Station(f.controller, f.predictor, f.reference, f.station.control_rate_hz,
                          cfg.predictor_uplink_s, cfg.predictor_downlink_s)
        P = np.zeros(L.N_PARAMS)
        _predictor(P, station)
        _controller(P, station)
        _pilot(P, f)
        if len(_STATIONS) >= 256:
            _STATIONS.clear()
        got = _STATIONS[key] = (P, station, tables(station))
    return got


def fixed_delay_schedules(cfg: SimConfig, dt_s: float) -> tuple[LinkSchedule, LinkSchedule] | None:
    """lockstep.link_schedules for a plain fixed-delay [link], without driving FixedDelay packet
    by packet (a FIFO with a fixed delay delivers send + delay in send order: the same floats);
    None when the link section is anything else (tests/sim/test_fast_engine.py holds the two equal)."""
    f = cfg.file
    fields = set(type(f.link).model_fields)
    if not fields <= FIXED_LINK_FIELDS | NETEM_FIELDS | INERT_WHEN_FIXED:
        return None
    if any(getattr(f.link, name) is not None for name in NETEM_FIELDS & fields):
        return None
    return _fixed_schedules(round(f.sim.duration_s * f.sim.plant_rate_hz),
                            round(f.sim.plant_rate_hz / f.station.control_rate_hz),
                            f.sim.plant_rate_hz // f.sim.telemetry_rate_hz, dt_s, float(f.link.uplink_delay_s),
                            float(f.link.downlink_delay_s))


@functools.lru_cache(maxsize=256)  # a batch's scenarios mostly share them; the arrays are read only
def _fixed_schedules(n_steps: int, spt: int, sptm: int, dt_s: float, up_s: float,
                     down_s: float) -> tuple[LinkSchedule, LinkSchedule]:
    """A command sent every spt plant steps, a sample every sptm, each delivered a fixed delay later."""
    up = np.arange(0, n_steps + 1, spt, dtype=np.int64) * dt_s
    down = np.arange(0, n_steps + 1, sptm, dtype=np.int64) * dt_s
    arrays = (up + up_s, np.arange(len(up), dtype=np.int64), down + down_s, np.arange(len(down), dtype=np.int64))
    for a in arrays:
        a.setflags(write=False)
    return LinkSchedule(*arrays[:2]), LinkSchedule(*arrays[2:])


def fixed_delay_counters(cfg: SimConfig) -> dict:
    """links.link_plan's counters for a plain fixed-delay [link]: every command, sample and
    TIMESYNC packet sent is delivered, in order (the test holds them equal to link_plan's)."""
    f = cfg.file
    n_steps = round(f.sim.duration_s * f.sim.plant_rate_hz)
    spt = round(f.sim.plant_rate_hz / f.station.control_rate_hz)
    n_sync = n_steps // (spt * round(f.station.control_rate_hz / f.link.timesync_hz)) + 1
    n_up, n_down = n_steps // spt + 1 + n_sync, n_steps // (f.sim.plant_rate_hz // f.sim.telemetry_rate_hz) + 1 + n_sync
    zero = {"lost": 0, "corrupted": 0, "dropped_limit": 0, "duplicated": 0, "reordered": 0}
    return {"uplink": {"sent": n_up, "delivered": n_up, **zero},
            "downlink": {"sent": n_down, "delivered": n_down, **zero}}


def prepare(cfg: SimConfig, schedules: tuple[LinkSchedule, LinkSchedule] | None = None) -> PackedRun:
    """The reference objects of lockstep.run (same seed, same order), read into a PackedRun
    (``schedules``: hand-made deliveries instead of the config's link, no counters then)."""
    f = cfg.file
    unc = ResolvedUncertainty.resolve(f.uncertainty, np.random.default_rng(f.sim.seed))
    vehicle = lockstep.build_vehicle(cfg, unc)
    P_station, station, tabs = _station_part(cfg)
    P = P_station.copy()  # the plant and loop entries are disjoint from the station's
    (_plant_first_order if isinstance(vehicle, FirstOrderVehicle) else _plant_nonlinear)(P, vehicle)
    _loop(P, cfg, vehicle.dt_s)
    counters: dict = {}  # hand-made schedules carry none
    n_ticks = int(P[L.N_STEPS]) // int(P[L.SPT]) + 1
    measured = None
    if station.measured_horizon:  # the TIMESYNC exchange too: the very plan lockstep.run drives
        if schedules is not None:
            raise ValueError("the measured horizon needs the config's link plan (its TIMESYNC), "
                             "not hand-made schedules")
        plan = link_plan(cfg, vehicle.dt_s)
        schedules, counters = (plan.uplink, plan.downlink), plan.counters
        measured = measured_link(station, plan, f.sim.telemetry_rate_hz, vehicle.dt_s, n_ticks, int(P[L.SPT]),
                                 int(P[L.SPTM]))
    if schedules is None:
        schedules = fixed_delay_schedules(cfg, vehicle.dt_s)
        if schedules is not None:
            counters = fixed_delay_counters(cfg)
        else:  # netem links: the very plan lockstep.run drives (sim.links.link_plan)
            plan = link_plan(cfg, vehicle.dt_s)
            schedules, counters = (plan.uplink, plan.downlink), plan.counters
    return PackedRun(cfg, P, schedules[0], schedules[1], tabs, station, unc, n_ticks, counters, measured)


def stack(scs: list[PackedRun]):
    """The scenarios' inputs as lanes_kernel takes them (before its output arrays): flat arrays with
    offsets, the tables shared by identity."""
    up_off = np.cumsum([0] + [len(s.up) for s in scs])
    down_off = np.cumsum([0] + [len(s.down) for s in scs])
    uniq: dict[int, int] = {}
    tabs: list[tuple] = []
    for s in scs:
        if id(s.tables) not in uniq:
            uniq[id(s.tables)] = len(tabs)
            tabs.append(s.tables)
    starts = [np.cumsum([0] + [t[k].shape[0] for t in tabs]) for k in range(3)]
    tab_off = np.array([[starts[k][uniq[id(s.tables)]] for k in range(3)] + [s.tables[k].shape[0] for k in range(3)]
                        for s in scs], dtype=np.int64)
    cat = [np.concatenate([t[k] for t in tabs]) for k in range(3)]
    return (np.stack([s.P for s in scs]),
            np.concatenate([s.up.deliver_t_s for s in scs]), np.concatenate([s.up.packet for s in scs]), up_off,
            np.concatenate([s.down.deliver_t_s for s in scs]), np.concatenate([s.down.packet for s in scs]),
            down_off, cat[0], cat[1], cat[2], tab_off, *_stack_measured(scs))


def _stack_measured(scs: list[PackedRun]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(down_tm, link_all, link_off) for lanes_kernel: each delivery's measured stamp (NaN, unread,
    for a known horizon), the measured scenarios' link rows and one unread row after them, and
    where each scenario's rows start (the unread row for a known horizon)."""
    ms = [s.measured for s in scs]
    down_tm = np.concatenate([m.down_t_meas if m is not None else np.full(len(s.down), np.nan)
                              for s, m in zip(scs, ms, strict=True)])
    rows = [m.rows for m in ms if m is not None]
    link_all = np.concatenate(rows + [np.zeros((1, L.LINK_ROW))])
    starts = np.cumsum([0] + [len(r) for r in rows])
    link_off, k = np.empty(len(scs), dtype=np.int64), 0
    for j, m in enumerate(ms):
        link_off[j] = starts[k] if m is not None else starts[-1]
        k += m is not None
    return down_tm, link_all, link_off
