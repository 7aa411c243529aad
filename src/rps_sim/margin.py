"""Delay margin: how much total link delay a controller/predictor pair tolerates.

The delay is split between uplink and downlink in the config's ratio (half and half when the
config has none), and the predictor's known delay follows the link (the paper's assumption
that the link delay is known), unless ``follow_predictor`` is False: then the predictor is held
at the config's **nominal** delays (``predictor.*_delay_s`` where set, else the config's own
``link.*_delay_s``, overrides applied, before the sweep) while the true link sweeps, so the
margin is one to a mis-estimated delay (rps-sim margin --fixed-predictor).

Four criteria:
- ``settled`` (the run's status is settled) and ``stable`` (settled, or a "limit cycle" in the
  angle error alone while the command stays calm, n_yc within 0.5 g peak to peak over the last
  5 s): window rules on one run of ``sim.duration_s``; the margin is the **largest** delay of the
  grid that passes, refined by bisection above it. The status looks at the last 5 s only, so a
  slowly decaying oscillation fails a 20 s run: these undersell a margin unless the runs are long.
- ``linear``: the spectral radius of the linearised sampled closed loop (sim.stability), no run;
  the margin is the **first** delay, scanning up from the first stable one, where the loop stops
  being stable, refined by bisection below it (``stable_from_s`` when that is not 0).
- ``long``: the envelope of a long nonlinear run (``long_s``, a doublet about trim) decays; the
  margin found as for ``linear``. ``limit_cycle`` (a sustained oscillation) fails it.
A margin at the grid's end is a lower bound (``at_grid_end``; printed "≥ max").
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from rps_gcs.metrics import N_YC_P2P_LIMIT_G
from rps_sim.config import load_sim_config
from rps_sim.simulation import simulate
from rps_sim.metrics import compute

CRITERIA = ("settled", "stable", "linear", "long")
LONG_S = 120.0


@dataclass(frozen=True)
class MarginResult:
    margin_s: float | None  # the margin (None: fails at the smallest delay tried)
    first_failure_s: float | None  # the first failing delay above the margin (None: none up to max)
    first_failure_status: str | None
    trace: tuple[tuple[float, str], ...]
    at_grid_end: bool = False  # passes at the largest delay tried: the margin is at least that
    stable_from_s: float | None = 0.0  # linear / long: the first stable grid delay (not 0: unstable below)
    predictor_s: tuple[float, float] | None = None  # held (up, down) predictor delays; None: followed the link

    @property
    def label(self) -> str:
        if self.margin_s is None:
            return "none"
        text = f"≥ {self.margin_s:.2f} s" if self.at_grid_end else f"{self.margin_s:.3f} s"
        return text if not self.stable_from_s else f"{text}, stable from {self.stable_from_s:.2f} s"


def nominal_predictor_delays(config: str, overrides: list[str] = ()) -> tuple[float, float]:
    """The (up, down) delays the predictor assumes at the config as given: its own
    ``predictor.*_delay_s`` where set, else the config's ``link.*_delay_s``."""
    cfg = load_sim_config(config, list(overrides))
    return cfg.predictor_uplink_s, cfg.predictor_downlink_s


def delay_sets(overrides: list[str], total_s: float, up_share: float,
               predictor: tuple[float, float] | None) -> list[str]:
    """The overrides for a true link of ``total_s``; the predictor told the same delays when
    ``predictor`` is None, else held at those (up, down) seconds."""
    up, down = total_s * up_share, total_s * (1.0 - up_share)
    p_up, p_down = (up, down) if predictor is None else predictor
    return list(overrides) + [f"link.uplink_delay_s={up}", f"link.downlink_delay_s={down}",
                              f"predictor.uplink_delay_s={p_up}", f"predictor.downlink_delay_s={p_down}"]


def status_at(config: str, overrides: list[str], total_s: float, up_share: float,
              follow: bool | tuple[float, float], criterion: str = "settled", long_s: float = LONG_S) -> str:
    """One delay's verdict. ``follow``: True, the predictor follows the link; False, it is held at
    the nominal delays of ``config`` + ``overrides``; an (up, down) pair, held at those."""
    if follow is True:
        predictor = None
    elif follow is False:
        predictor = nominal_predictor_delays(config, overrides)
    else:
        predictor = (float(follow[0]), float(follow[1]))
    sets = delay_sets(overrides, total_s, up_share, predictor)
    if criterion in ("linear", "long"):
        from rps_sim.stability import LONG_RUN_SETS, linear_verdict, long_status

        if criterion == "linear":
            return linear_verdict(load_sim_config(config, sets)).status
        long_cfg = load_sim_config(config, sets + LONG_RUN_SETS + [f"sim.duration_s={long_s}"])
        return long_status(simulate(long_cfg)[0])[0]
    m = compute(simulate(load_sim_config(config, sets))[0])  # the fast engine where it applies
    if criterion == "stable" and m["status"] == "limit_cycle" and m["n_yc_peak_to_peak_last_5s_g"] <= N_YC_P2P_LIMIT_G:
        return "settled"  # calm command, slow angle error: stable by this criterion
    return m["status"]


def delay_margin(config: str, overrides: list[str] = (), max_s: float = 2.0, step_s: float = 0.1,
                 tol_s: float = 0.01, follow_predictor: bool = True, criterion: str = "linear",
                 long_s: float = LONG_S) -> MarginResult:
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    loaded = load_sim_config(config, list(overrides))
    cfg = loaded.file
    total = cfg.link.uplink_delay_s + cfg.link.downlink_delay_s
    share = cfg.link.uplink_delay_s / total if total > 0 else 0.5
    held = None if follow_predictor else (loaded.predictor_uplink_s, loaded.predictor_downlink_s)

    def status(d: float) -> str:
        return status_at(config, list(overrides), d, share, True if held is None else held, criterion, long_s)

    grid = [i * step_s for i in range(int(round(max_s / step_s)) + 1)]
    if criterion in ("linear", "long"):
        r = _first_crossing(status, grid, tol_s)
    else:
        r = _largest_settled(status, grid, tol_s)
    return replace(r, predictor_s=held)


def _bisect(status, lo: float, hi: float, bad_status: str, good: str, tol_s: float, trace: list):
    for _ in range(20):  # bounded
        if hi - lo <= tol_s:
            break
        mid = 0.5 * (lo + hi)
        st = status(mid)
        trace.append((mid, st))
        if st == good:
            lo = mid
        else:
            hi, bad_status = mid, st
    return lo, hi, bad_status


def _first_crossing(status, grid: list[float], tol_s: float) -> MarginResult:
    """Scan up to the first stable delay, on until the loop is no longer stable, then bisect
    that crossing. A loop unstable at small delays (SPASM ε = 0.1's zero-delay chatter) and
    stable above is reported with ``stable_from_s``, the first stable grid delay."""
    trace: list[tuple[float, str]] = []
    stable_from = None
    for d in grid:
        st = status(d)
        trace.append((d, st))
        if st == "stable" and stable_from is None:
            stable_from = d
        elif st != "stable" and stable_from is not None:
            break
    else:
        if stable_from is None:
            return MarginResult(None, trace[0][0], trace[0][1], tuple(trace))
        return MarginResult(grid[-1], None, None, tuple(trace), at_grid_end=True, stable_from_s=stable_from)
    lo, hi, bad = _bisect(status, trace[-2][0], trace[-1][0], trace[-1][1], "stable", tol_s, trace)
    return MarginResult(lo, hi, bad, tuple(sorted(trace)), stable_from_s=stable_from)


def _largest_settled(status, grid: list[float], tol_s: float) -> MarginResult:
    """The whole grid (settling need not be monotonic in the delay), then bisection above the
    largest settled point."""
    trace = [(d, status(d)) for d in grid]
    settled = [d for d, st in trace if st == "settled"]
    if not settled:
        return MarginResult(None, trace[0][0], trace[0][1], tuple(trace))
    top = max(settled)
    after = [(d, st) for d, st in trace if d > top]
    if not after:
        return MarginResult(top, None, None, tuple(trace), at_grid_end=True)
    lo, hi, bad = _bisect(status, top, after[0][0], after[0][1], "settled", tol_s, trace)
    return MarginResult(lo, hi, bad, tuple(sorted(trace)))
