"""The fast engine (rps_sim.fast) against the reference lockstep.run: every tick and
truth array within 1e-9 on the case files and variants, the batch's metrics equal to
metrics.compute on the reference, and supports() naming what falls back."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numba import njit

from rps_gcs.prediction.history import CommandHistory
from rps_gcs.prediction.linear_model import LinearModel, transition
from rps_gcs.station import StationTick
from rps_sim import lockstep
from rps_sim.config import load_sim_config
from rps_sim.fast import history as fh
from rps_sim.fast import layout as L
from rps_sim.fast import plant
from rps_sim.fast import run, run_batch, supports
from rps_sim.fast.batch import simulate_lanes
from rps_sim.fast.lanes import LANES
from rps_sim.fast.pack import fixed_delay_counters, fixed_delay_schedules, prepare
from rps_sim.fast.result import FastResult
from rps_sim.metrics import compute
from rps_sim.pilot_metrics import pilot_metrics
from rps_sim.schedule import LinkSchedule
from rps_vehicle_emu.vehicle.vehicle import VehicleSample

TOL = 1e-9
CASES = ["case1", "case2", "case3_short", "case3_long"]


def _cfg(case: str, *sets: str):
    return load_sim_config(f"configs/{case}.toml", list(sets))


def assert_same_run(ref, fast) -> None:
    assert fast.stopped_early == ref.stopped_early
    assert len(fast.tick_rows) == len(ref.ticks)
    # the simulators run without the station's age bound: only a measured horizon over its bound holds
    assert not ref.array("stale").any() or ref.config.file.predictor.horizon == "measured"
    for name in L.TICK_FIELDS:
        a, b = ref.array(name).astype(float), fast.array(name).astype(float)
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        assert np.array_equal(a[np.isinf(a)], b[np.isinf(a)]), name  # sample_age_s before any sample
        ok = np.isfinite(a)
        assert np.max(np.abs(a[ok] - b[ok]), initial=0.0) <= TOL, name
    for f in dataclasses.fields(VehicleSample):
        assert np.max(np.abs(ref.truth_array(f.name) - fast.truth_array(f.name))) <= TOL, f.name


@pytest.mark.parametrize("case", CASES)
def test_each_case_file_full_length_matches_the_reference(case):
    cfg = _cfg(case)
    assert supports(cfg) is None
    ref, fast = lockstep.run(cfg), run(cfg)
    assert_same_run(ref, fast)
    m_ref, m_fast = compute(ref), compute(fast)
    m_ref.pop("sim_wall_s"), m_fast.pop("sim_wall_s")
    _same_metrics(m_ref, m_fast)


def _same_metrics(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], float):
            assert b[k] == pytest.approx(a[k], abs=TOL), k
        elif isinstance(a[k], list):
            assert np.allclose(a[k], b[k], atol=TOL, rtol=0), k
        else:
            assert a[k] == b[k], k


VARIANTS = {
    "lqr": ("case2", "controller.kind=lqr"),
    "dsmc": ("case2", "controller.kind=dsmc"),
    "direct": ("case2", "controller.kind=direct"),
    "paper": ("case2", "predictor.kind=paper"),
    "none": ("case3_short", "predictor.kind=none"),
    "reference_load": ("case2", "controller.spasm.surface=reference_load"),
    "spasm_integral": ("case2", "controller.spasm.k_i=0.5"),
    "spasm_integral_saturating": ("case2", "controller.spasm.k_i=2.0", "controller.n_yc_max_g=1.0",
                                  "controller.spasm.surface=reference_load"),
    "preview_now": ("case2", "reference.preview=now"),
    "doublet": ("case2", "reference.profile.kind=doublet", "reference.profile.width_s=1.5",
                "reference.profile.start_s=0.5"),
    "sweep": ("case3_long", "reference.profile.kind=sweep", "reference.profile.sweep_duration_s=5",
              "reference.profile.sweep_f1_hz=1.0"),
    "hold": ("case1", "reference.profile.kind=hold"),
    "first_order": ("case2", "vehicle.model=first_order"),
    "vehicle_delay": ("case2", "predictor.vehicle_delay_s=0.05", "predictor.kind=paper"),
    "random_uncertainty": ("case2", "uncertainty.mode=random", "sim.seed=7"),
    "measured": ("case2", "predictor.horizon=measured"),
    "smith": ("case2", "predictor.kind=smith"),
    "filtered_smith": ("case2", "predictor.kind=filtered_smith"),
    "filtered_smith_random": ("case2", "predictor.kind=filtered_smith", "uncertainty.mode=random", "sim.seed=3"),
    "smith_dsmc_measured_jitter": ("case2", "predictor.kind=smith", "controller.kind=dsmc",
                                   "predictor.horizon=measured", "link.uplink_netem=delay 250ms 30ms loss 5%",
                                   "link.downlink_netem=delay 250ms 60ms loss 2%"),
    "filtered_smith_measured_loss": ("case2", "predictor.kind=filtered_smith", "predictor.horizon=measured",
                                     "link.uplink_netem=delay 250ms 10ms loss 10%",
                                     "link.downlink_netem=delay 250ms 10ms loss 10%"),
    "measured_jitter_loss": ("case2", "predictor.horizon=measured", "link.uplink_netem=delay 250ms 30ms loss 5%",
                             "link.downlink_netem=delay 250ms 60ms loss 2%"),
    "measured_paper_preview_now": ("case2", "predictor.horizon=measured", "predictor.kind=paper",
                                   "reference.preview=now", "link.uplink_netem=delay 250ms 20ms",
                                   "link.downlink_netem=delay 250ms 40ms"),
    "measured_over_its_bound": ("case2", "predictor.horizon=measured", "predictor.max_horizon_s=0.55",
                                "link.uplink_netem=delay 250ms 100ms", "link.downlink_netem=delay 250ms 100ms"),
    # eq. (12) read implicitly: the command a fixed point (prediction.implicit's solve, compiled)
    "paper_implicit": ("case2", "predictor.kind=paper_implicit"),
    "paper_implicit_lqr": ("case3_short", "predictor.kind=paper_implicit", "controller.kind=lqr"),
    "paper_implicit_dsmc_measured": ("case2", "predictor.kind=paper_implicit", "controller.kind=dsmc",
                                     "predictor.horizon=measured", "link.uplink_netem=delay 250ms 30ms loss 5%",
                                     "link.downlink_netem=delay 250ms 60ms"),
    "paper_implicit_integral_at_the_limit": ("case2", "predictor.kind=paper_implicit", "controller.spasm.k_i=2.0",
                                             "controller.n_yc_max_g=1.0", "controller.spasm.surface=reference_load"),
    "paper_implicit_pilot": ("case2", "predictor.kind=paper_implicit", "pilot.source=model",
                             "pilot.model.crossover_radps=0.25"),
    # the crossover pilot model in the loop (rps_gcs.pilot.model): flying n_yc itself, commanding
    # gamma to a station loop, its delay a whole number of ticks or none, the output limit reached
    "pilot_direct": ("case2", "pilot.source=model", "controller.kind=direct"),
    "pilot_direct_delayed_lag": ("case2", "pilot.source=model", "controller.kind=direct",
                                 "pilot.model.looks_at=delayed",
                                 "pilot.model.lag_s=0.1", "pilot.model.crossover_radps=1.5"),
    "pilot_spasm": ("case2", "pilot.source=model", "pilot.model.crossover_radps=0.25", "pilot.model.lag_s=0.1"),
    "pilot_spasm_integral_limited": ("case2", "pilot.source=model", "pilot.model.effective_delay_s=0.2",
                                     "pilot.model.output_limit=0.2", "controller.spasm.k_i=0.5"),
    "pilot_lqr_no_delay": ("case3_short", "pilot.source=model", "controller.kind=lqr",
                           "pilot.model.effective_delay_s=0", "pilot.model.looks_at=delayed"),
    "pilot_dsmc_first_order": ("case2", "pilot.source=model", "controller.kind=dsmc", "vehicle.model=first_order"),
    "pilot_smith_measured_jitter": ("case2", "pilot.source=model", "controller.kind=direct", "predictor.kind=smith",
                                    "predictor.horizon=measured", "link.uplink_netem=delay 250ms 30ms loss 5%",
                                    "link.downlink_netem=delay 250ms 60ms loss 2%"),
}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_variants_match_the_reference(name):
    case, *sets = VARIANTS[name]
    cfg = _cfg(case, "sim.duration_s=6", *sets)
    assert supports(cfg) is None
    ref, fast = lockstep.run(cfg), run(cfg)
    assert_same_run(ref, fast)
    assert_same_pilot(ref, fast)


def assert_same_pilot(ref, fast) -> None:
    """The pilot model's task per tick (NaN without one) within TOL."""
    a, b = np.asarray(ref.pilot_target_rad, dtype=float), np.asarray(fast.pilot_target_rad, dtype=float)
    assert a.shape == b.shape and np.array_equal(np.isnan(a), np.isnan(b))
    assert np.max(np.abs(a - b), initial=0.0, where=~np.isnan(a)) <= TOL
    assert np.isnan(a).all() == (ref.config.file.pilot.source == "profile")


@pytest.mark.parametrize("looks_at,delay_s", [("delayed", 1.0), ("quickened", 1.0), ("delayed", 0.0),
                                              ("quickened", 0.0)])
def test_the_pilot_in_the_loop_runs_match_the_reference(looks_at, delay_s):
    """tests/sim/test_pilot_in_the_loop.py's runs, full length (the delayed marker's PIO at 1 s
    included): every tick, the truth, the pilot's task and pilot_metrics on the fast engine."""
    cfg = _cfg("case2", "pilot.source=model", f"pilot.model.looks_at={looks_at}", "pilot.model.crossover_radps=1.5",
               "pilot.model.lag_s=0.1", "controller.kind=direct", f"link.uplink_delay_s={delay_s / 2}",
               f"link.downlink_delay_s={delay_s / 2}", "sim.duration_s=30", "sim.plant_rate_hz=500",
               "station.control_rate_hz=100", "sim.telemetry_rate_hz=100")
    assert supports(cfg) is None
    ref, fast = lockstep.run(cfg), run(cfg)
    assert_same_run(ref, fast)
    assert_same_pilot(ref, fast)
    _same_metrics(pilot_metrics(ref), pilot_metrics(fast))


def test_pilot_and_implicit_runs_share_a_lane_group():
    """Each lane's pilot reads its own delay line (of its own length) beside lanes without a pilot,
    and an implicit solve's trials leave its neighbours' laws alone."""
    cfgs = [_cfg("case2", "sim.duration_s=4", *sets) for sets in
            (["pilot.source=model", "controller.kind=direct", "pilot.model.effective_delay_s=0.5"], [],
             ["pilot.source=model", "pilot.model.crossover_radps=0.25", "pilot.model.effective_delay_s=0.05"],
             ["pilot.source=model", "controller.kind=direct", "pilot.model.looks_at=delayed",
              "uncertainty.mode=random", "sim.seed=2"], ["predictor.kind=paper_implicit", "controller.kind=lqr"],
             ["predictor.kind=paper_implicit", "pilot.source=model", "pilot.model.crossover_radps=0.25"])]
    for cfg, fast in zip(cfgs, _lane_results(cfgs), strict=True):
        ref = lockstep.run(cfg)
        assert_same_run(ref, fast)
        assert_same_pilot(ref, fast)


def test_an_envelope_stop_ends_both_runs_at_the_same_tick():
    cfg = _cfg("case2", "reference.profile.amplitude_rad=1.2")  # overshoots |gamma| = 1.2 rad
    ref, fast = lockstep.run(cfg), run(cfg)
    assert ref.stopped_early == "envelope"
    assert len(ref.ticks) < 4001
    assert_same_run(ref, fast)


def _impaired(s: LinkSchedule, rng, jitter_s: float, loss: float, dup: float) -> LinkSchedule:
    """Jitter (hence reordering), loss and duplicates, built by hand on a fixed-delay schedule."""
    t = s.deliver_t_s + rng.uniform(0.0, jitter_s, len(s))
    keep = rng.uniform(size=len(s)) >= loss
    t, p = t[keep], s.packet[keep]
    twice = rng.uniform(size=len(t)) < dup
    t = np.concatenate([t, t[twice] + rng.uniform(0.0, 0.05, twice.sum())])
    p = np.concatenate([p, p[twice]])
    order = np.argsort(t, kind="stable")
    return LinkSchedule(t[order], p[order])


def test_a_reordered_duplicated_lossy_schedule_matches_the_reference(monkeypatch):
    cfg = _cfg("case2", "sim.duration_s=8")
    rng = np.random.default_rng(3)
    up, down = lockstep.link_schedules(cfg, 1.0 / cfg.file.sim.plant_rate_hz)
    sched = (_impaired(up, rng, 0.03, 0.1, 0.1), _impaired(down, rng, 0.04, 0.2, 0.1))
    assert np.any(np.diff(sched[1].packet) < 0) and len(np.unique(sched[1].packet)) < len(sched[1].packet)
    plan = dataclasses.replace(lockstep.link_plan(cfg, 1.0 / cfg.file.sim.plant_rate_hz), uplink=sched[0],
                               downlink=sched[1])
    monkeypatch.setattr(lockstep, "link_plan", lambda c, dt: plan)
    assert_same_run(lockstep.run(cfg), run(cfg, sched))


def test_fixed_delay_counters_equal_the_link_plans():
    for case in CASES:
        cfg = _cfg(case)
        assert fixed_delay_counters(cfg) == lockstep.link_plan(cfg, 1.0 / cfg.file.sim.plant_rate_hz).counters


def test_a_netem_link_runs_on_the_fast_engine_as_on_the_reference():
    cfg = _cfg("case2", "sim.duration_s=6", "link.uplink_netem=delay 250ms 20ms loss 5%",
               "link.downlink_netem=delay 250ms 30ms duplicate 2% reorder 5%")
    assert supports(cfg) is None
    ref, fast = lockstep.run(cfg), run(cfg)
    assert_same_run(ref, fast)
    assert fast.link_counters == ref.link_counters and ref.link_counters["uplink"]["lost"] > 0


def test_fixed_delay_schedules_equal_driving_the_link():
    for case in CASES:
        cfg = _cfg(case)
        dt = 1.0 / cfg.file.sim.plant_rate_hz
        for a, b in zip(fixed_delay_schedules(cfg, dt), lockstep.link_schedules(cfg, dt)):
            assert np.array_equal(a.deliver_t_s, b.deliver_t_s) and np.array_equal(a.packet, b.packet)


def test_batch_metrics_equal_metrics_compute_on_the_reference():
    cfgs = [_cfg("case2", "sim.duration_s=6", f"sim.seed={s}", "uncertainty.mode=random") for s in range(3)]
    cfgs += [_cfg("case3_long", "sim.duration_s=6", "controller.kind=lqr"),
             _cfg("case1", "sim.duration_s=6", "predictor.kind=smith")]  # the last falls back
    got = run_batch(cfgs, threads=2)
    one_each = run_batch(cfgs, threads=2, chunk=1)  # more chunks than threads, in any order
    for cfg, m, m1 in zip(cfgs, got, one_each, strict=True):
        want = compute(lockstep.run(cfg))
        want.pop("sim_wall_s"), m.pop("sim_wall_s"), m1.pop("sim_wall_s")
        _same_metrics(want, m)
        _same_metrics(want, m1)


def _lane_results(cfgs):
    """simulate_lanes on cfgs (one lane group) as FastResults, for assert_same_run."""
    scs = [prepare(c) for c in cfgs]
    ticks, truth, rows, stops = simulate_lanes(scs)
    return [FastResult(sc.cfg, ticks[j, :rows[j]].copy(), truth[j, :rows[j]].copy(), sc.unc, L.STOP_NAMES[stops[j]],
                       0.0, sc.station.predictor, link_counters=sc.link_counters)
            for j, sc in enumerate(scs)]


def test_a_lane_group_of_the_case_files_matches_the_reference_lane_by_lane():
    """The batch's kernel (lanes.py: the plant in SIMD lanes), full length: the four case files,
    Case II drawn at random, without uncertainty and with an envelope stop in one group of LANES."""
    cfgs = [_cfg(c) for c in CASES] + [_cfg("case2", "uncertainty.mode=random", "sim.seed=4"),
                                       _cfg("case2", "uncertainty.enabled=false"),
                                       _cfg("case2", "reference.profile.amplitude_rad=1.2"),
                                       _cfg("case3_long", "uncertainty.mode=random", "sim.seed=5")]
    assert len(cfgs) == LANES
    results = _lane_results(cfgs)
    for cfg, fast in zip(cfgs, results, strict=True):
        assert_same_run(lockstep.run(cfg), fast)
    assert results[6].stopped_early == "envelope" and [r.stopped_early for r in results].count(None) == 7


def test_a_scenario_gives_the_same_numbers_alone_or_in_any_lane_group():
    """A lane's arithmetic does not depend on its neighbours or its place: run() (alone) and any
    grouping of run_batch give the same bits, so a campaign's table does not depend on its batches."""
    cfgs = [_cfg("case2", "sim.duration_s=3", *sets) for sets in
            ([], ["uncertainty.enabled=false"], ["uncertainty.mode=random", "sim.seed=3"], ["controller.kind=lqr"],
             ["reference.profile.amplitude_rad=1.2"])]
    alone = [run(c) for c in cfgs]
    for order in ([0, 1, 2, 3, 4], [4, 2, 0]):
        for i, fast in zip(order, _lane_results([cfgs[i] for i in order]), strict=True):
            assert np.array_equal(fast.tick_rows, alone[i].tick_rows, equal_nan=True)
            assert np.array_equal(fast.truth_rows, alone[i].truth_rows)
    together, one_each = run_batch(cfgs, threads=1), [run_batch([c], threads=1)[0] for c in cfgs]
    for a, b in zip(together, one_each, strict=True):
        a.pop("sim_wall_s"), b.pop("sim_wall_s")
        assert a == b


def test_a_part_filled_lane_group_of_variants_matches_the_reference():
    """Controllers, predictors, references and an impaired link side by side, fewer than LANES."""
    names = ["lqr", "dsmc", "direct", "paper", "none", "reference_load", "preview_now", "doublet", "sweep",
             "hold", "vehicle_delay", "random_uncertainty", "measured_jitter_loss", "filtered_smith"]
    cfgs = [_cfg(VARIANTS[n][0], "sim.duration_s=6", *VARIANTS[n][1:]) for n in names]
    cfgs.append(_cfg("case2", "sim.duration_s=6", "link.uplink_netem=delay 250ms 20ms loss 5%",
                     "link.downlink_netem=delay 250ms 30ms duplicate 2% reorder 5%"))
    groups = [cfgs[:LANES], cfgs[LANES:]]
    assert 0 < len(groups[1]) < LANES
    for group in groups:
        for cfg, fast in zip(group, _lane_results(group), strict=True):
            assert_same_run(lockstep.run(cfg), fast)


@pytest.mark.parametrize("sets, word", [
    (("vehicle.model=jsbsim",), "jsbsim"),
])
def test_supports_names_the_reason_for_a_fallback(sets, word):
    reason = supports(_cfg("case2", *sets))
    assert reason is not None and word in reason


def test_closed_form_transition_equals_van_loan():
    for theta0 in (0.0, 0.3):
        m = LinearModel.paper(246.0, 0.28, theta0)
        P = np.zeros(L.N_PARAMS)
        P[L.A00:L.A11 + 1], P[L.B0:L.B1 + 1] = m.A.ravel(), m.B
        for tau in (0.0, 1e-5, 0.00317, 0.005, 0.3, 0.8):
            phi, theta = transition(m.A, tau)
            want = [*phi.ravel(), *(theta @ m.B)]
            assert np.allclose(fh.transition(P, tau), want, rtol=1e-13, atol=1e-16)


def test_compiled_history_answers_like_command_history_across_pruning():
    """The same functions, compiled over arrays and interpreted over CommandHistory's lists."""
    rng = np.random.default_rng(0)
    h, keep = CommandHistory(0.0, keep_s=1.0), 1.0
    rt, ru = np.empty(2000), np.empty(2000)
    base, n = 0, 0
    seg_d, seg_u = np.empty(2003), np.empty(2003)
    for k in range(1500):
        t, u = k * 0.005, float(rng.normal())
        h.record(t, u)
        base, n = fh.record(rt, ru, base, n, t, u, keep)
        for q in (t - 3.0, t - 0.97, t - 0.2, t):
            assert fh.value_at(rt, ru, base, n, q, 0.0) == h.value_at(q)
            m = fh.segments(rt, ru, base, n, q - 0.1234, t + 0.001, 0.0, seg_d, seg_u)
            assert list(zip(seg_d[:m], seg_u[:m])) == h.segments(q - 0.1234, t + 0.001)
    assert base > 0  # pruned on the way
    assert math.isfinite(seg_d[0])


@njit(error_model="numpy")
def _stage_air_lanes(W, h0, g0, h, g):
    """plant.lanes_stage_air for the points (h, g) off (h0, g0), one a lane; (air rows, libm flags)."""
    for j in range(plant.LANES):
        W[plant.R_PREV, j], W[plant.R_PREV + 1, j] = h0[j], g0[j]
        W[plant.R_XS + 4, j], W[plant.R_XS + 2, j] = h[j], g[j]
        plant.lane_air(W, j, h0[j], g0[j], plant.R_BASE)
    plant.lanes_fix(W, plant.lanes_stage_air(W, plant.R_XS, plant.R_AIR), plant.R_XS, plant.R_AIR)
    return W[plant.R_AIR:plant.R_AIR + 4].copy(), W[plant.R_FLAG].copy()


def test_rk4_stage_air_is_libm_to_round_off():
    """plant.lanes_stage_air (a stage's exp/sqrt/sin/cos off the step's first point) against libm
    near and far from that point, across the 11 km tropopause and the 150 K floor."""
    from rps_sim.fast.pack import prepare

    P = prepare(_cfg("case2")).P
    W = np.zeros((plant.N_ROWS, plant.LANES))
    W[:L.N_PARAMS] = P[:, None]
    rng = np.random.default_rng(5)
    n = plant.LANES
    for _ in range(300):
        h0, g0 = rng.uniform(0.0, 14000.0, n), rng.uniform(-1.2, 1.2, n)
        dh, dg = rng.normal(0.0, 0.05, n), rng.normal(0.0, 3e-4, n)
        far = rng.random(n) < 0.1  # not small: libm
        dh[far], dg[far] = rng.normal(0.0, 500.0, far.sum()), rng.normal(0.0, 0.1, far.sum())
        got, libm = _stage_air_lanes(W, h0, g0, h0 + dh, g0 + dg)
        assert np.all(libm[far] == 1.0)
        h, g = h0 + dh, g0 + dg
        temp = P[L.T0K] - P[L.LAPSE] * np.minimum(h, 11000.0)
        want = (P[L.RHO0] * np.exp(-(h - P[L.H0]) / P[L.HS]), 1.0 / np.sqrt(P[L.GR] * np.maximum(temp, 150.0)),
                np.sin(g), np.cos(g))
        for a, b in zip(got, want):
            assert np.all(np.abs(a - b) <= 1e-15 * np.maximum(np.abs(b), 1e-3)), (h0, g0, dh, dg)  # a few ulp


def test_step_entry_remembers_the_closed_form_bit_for_bit():
    """history.step_entry's memory (MEMO_N keys a lane): each duration's values are the closed form's
    own bits whether computed or remembered, through more keys than it holds (slots reused); the
    control period's entry comes from the table."""
    sc = prepare(_cfg("case2"))
    step_tab = sc.tables[2]
    P = tuple(sc.P)
    q = P[L.STEP_QUANTUM]
    win = np.empty(fh.WIN_SIZE)
    fh.window_init(win)
    keys = [1234, 777, 4321, 50, 999, 1234, 1234, 6]  # more distinct keys than MEMO_N, some repeated
    assert len(set(keys)) > fh.MEMO_N
    for _ in range(3):
        for key in keys:
            assert fh.step_entry(P, step_tab, win, key * q) == fh.transition(P, key * q), key
    row = step_tab[0]
    assert fh.step_entry(P, step_tab, win, row[0] * q) == tuple(row[1:])


def test_kept_run_sum_answers_like_propagating_every_segment():
    """history.propagate_window (the run sum kept from tick to tick) against segments + propagate
    on the case II station's own tables: steady ticks, a telemetry sample that jumps back and forth
    (reordered, lost), irregular command times, past the table's length and the resync."""
    from rps_sim.fast.pack import prepare

    sc = prepare(_cfg("case2"))
    run_pow, run_w, step_tab = sc.tables
    P = tuple(sc.P)
    rng = np.random.default_rng(3)
    n_max = 3000
    rt, ru, seg_d, seg_u = np.empty(n_max), np.empty(n_max), np.empty(n_max + 3), np.empty(n_max + 3)
    win, memo = np.empty(fh.WIN_SIZE), np.empty(fh.WIN_SIZE)
    fh.window_init(win)
    fh.window_init(memo)
    base, n, kept, fallbacks = 0, 0, 0, 0
    for k in range(n_max - 1):
        now = k * 0.005 + (0.0011 if 1500 <= k < 1520 and k % 5 == 0 else 0.0)  # a few irregular records
        age = 0.25 + (k % 2) * 0.005 + (0.02 * rng.integers(0, 4) if k % 7 == 0 else 0.0)
        t0 = now - age - 0.25
        x = (float(rng.normal()), float(rng.normal()))
        m = fh.segments(rt, ru, base, n, t0, now, 0.0, seg_d, seg_u)
        want = fh.propagate(P, memo, run_pow, run_w, step_tab, seg_d, seg_u, m, *x)
        done, y0, y1 = fh.propagate_window(P, win, run_pow, run_w, step_tab, rt, ru, base, n, t0, now, *x)
        if done:
            kept += 1
            assert abs(y0 - want[0]) < 1e-12 and abs(y1 - want[1]) < 1e-12, k
        else:
            fallbacks += 1
        base, n = fh.record(rt, ru, base, n, now, float(rng.normal()), 5.0)
        fh.window_append(P, win, run_pow, run_w, rt, ru, n)
    assert kept > 0.85 * n_max and fallbacks > 100  # both paths ran


def test_rps_sim_picks_the_engine_and_says_which(tmp_path, capsys):
    import json

    from rps_sim.cli import main

    got = {}
    for engine in ("auto", "reference"):
        argv = ["configs/case2.toml", "--out", str(tmp_path / engine), "--no-figures", "--no-rrd", "--engine", engine,
                "--set", "sim.duration_s=4"]
        assert main(argv) == 0
        got[engine] = json.loads((tmp_path / engine / "metrics.json").read_text())
    assert got["auto"].pop("engine") == "fast" and got["reference"].pop("engine") == "reference"
    got["auto"].pop("sim_wall_s"), got["reference"].pop("sim_wall_s")
    _same_metrics(got["reference"], got["auto"])
    argv = ["configs/case2.toml", "--out", str(tmp_path / "x"), "--engine", "fast", "--set", "vehicle.model=jsbsim"]
    assert main(argv) == 2 and "jsbsim" in capsys.readouterr().err


def test_the_kernel_cache_is_dropped_as_one_when_a_source_changes(tmp_path):
    from rps_sim.fast import jit_cache

    (tmp_path / "lanes.lanes_kernel-1.py311.nbi").write_text("stale")
    assert jit_cache.drop_stale_cache(tmp_path) is True
    assert not list(tmp_path.glob("*.nbi"))
    (tmp_path / "lanes.lanes_kernel-1.py311.nbi").write_text("fresh")
    assert jit_cache.drop_stale_cache(tmp_path) is False  # same sources: kept
    assert list(tmp_path.glob("*.nbi"))


@njit
def _turn_lanes(W):
    """plant.lanes_turn twice (t -> t + h/2 -> t + h), as lanes_step turns the oscillator."""
    plant.lanes_turn(W, plant.R_OSC, plant.R_MID)
    plant.lanes_turn(W, plant.R_MID, plant.R_END)


def test_the_d_i_oscillator_gives_the_sines_the_reference_evaluates():
    """plant.lanes_turn carried over a whole run's steps (half a step at a time, libm again every
    OSC_RESYNC steps, as the kernel does) against the reference's disturbances at t, t + h/2, t + h."""
    from rps_sim.fast.pack import prepare
    from rps_vehicle_emu.vehicle.model import ResolvedUncertainty

    cfg = _cfg("case2")
    P = prepare(cfg).P
    unc = ResolvedUncertainty.resolve(cfg.file.uncertainty, np.random.default_rng(0))
    amp = np.array([a for a, _ in unc.d])
    h = P[L.DT]
    W = np.zeros((plant.N_ROWS, plant.LANES))
    W[plant.R_HALF:plant.R_HALF + 10, 0] = plant.osc_at(P, 0.5 * h)
    worst = 0.0
    for k in range(20000):
        t = 0.0 + k * h
        if k % plant.OSC_RESYNC == 0:
            W[plant.R_OSC:plant.R_OSC + 10, 0] = plant.osc_at(P, t)
        _turn_lanes(W)
        for row, tj in ((plant.R_OSC, t), (plant.R_MID, t + 0.5 * h), (plant.R_END, t + h)):
            want = [a * math.sin(w * tj) for a, w in unc.d]  # model.make_dynamics' d_i
            worst = max(worst, float(np.max(np.abs(amp * W[row:row + 5, 0] - want))))
        W[plant.R_OSC:plant.R_OSC + 10, 0] = W[plant.R_END:plant.R_END + 10, 0]
    assert worst < 1e-14, worst  # amplitudes 0.001-0.06


def test_the_output_rows_follow_the_reference_records_field_order():
    assert L.TICK_FIELDS == tuple(f.name for f in dataclasses.fields(StationTick))
    assert L.TRUTH_FIELDS == tuple(f.name for f in dataclasses.fields(VehicleSample))
