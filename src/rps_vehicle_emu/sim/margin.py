"""Delay margin: the largest total link delay at which a controller/predictor pair settles.

The delay is split between uplink and downlink in the config's ratio (half and half when the
config has none), and the predictor's known delay follows the link (the paper's assumption
that the link delay is known), unless ``follow_predictor`` is False.

Two criteria: ``settled`` (the run's status is settled) and ``stable`` (settled, or a
"limit cycle" in the angle error alone while the command stays calm, n_yc within 0.5 g peak to
peak over the last 5 s: a prediction that cannot foresee the d_i over a long horizon leaves a
slow tracking error, not an oscillating loop). Run them on long runs (``sim.duration_s=60``):
the status looks at the last 5 s only, so a slowly decaying oscillation fails a 20 s run.
"""

from __future__ import annotations

from dataclasses import dataclass

from rps_vehicle_emu.sim.config import load_sim_config
from rps_vehicle_emu.sim.engine import simulate
from rps_gcs.metrics import N_YC_P2P_LIMIT_G
from rps_vehicle_emu.sim.metrics import compute


@dataclass(frozen=True)
class MarginResult:
    margin_s: float | None  # largest settled total delay (None: settles nowhere on the grid)
    first_failure_s: float | None  # the first failing delay above the margin (None: none up to max)
    first_failure_status: str | None
    trace: tuple[tuple[float, str], ...]


def status_at(config: str, overrides: list[str], total_s: float, up_share: float, follow: bool,
              criterion: str = "settled") -> str:
    up, down = total_s * up_share, total_s * (1.0 - up_share)
    sets = list(overrides) + [f"link.uplink_delay_s={up}", f"link.downlink_delay_s={down}"]
    if follow:
        sets += [f"predictor.uplink_delay_s={up}", f"predictor.downlink_delay_s={down}"]
    m = compute(simulate(load_sim_config(config, sets))[0])  # the fast engine where it applies
    if criterion == "stable" and m["status"] == "limit_cycle" and m["n_yc_peak_to_peak_last_5s_g"] <= N_YC_P2P_LIMIT_G:
        return "settled"  # calm command, slow angle error: stable by this criterion
    return m["status"]


def delay_margin(config: str, overrides: list[str] = (), max_s: float = 2.0, step_s: float = 0.1,
                 tol_s: float = 0.01, follow_predictor: bool = True, criterion: str = "settled") -> MarginResult:
    if criterion not in ("settled", "stable"):
        raise ValueError(f"criterion must be 'settled' or 'stable', got {criterion!r}")
    cfg = load_sim_config(config, list(overrides)).file
    total = cfg.link.uplink_delay_s + cfg.link.downlink_delay_s
    share = cfg.link.uplink_delay_s / total if total > 0 else 0.5
    trace: list[tuple[float, str]] = []
    n = int(round(max_s / step_s))
    for i in range(n + 1):  # the whole grid: settling need not be monotonic in the delay
        d = i * step_s
        trace.append((d, status_at(config, list(overrides), d, share, follow_predictor, criterion)))
    settled = [d for d, st in trace if st == "settled"]
    if not settled:
        return MarginResult(None, trace[0][0], trace[0][1], tuple(trace))
    top = max(settled)
    after = [(d, st) for d, st in trace if d > top]
    if not after:
        return MarginResult(top, None, None, tuple(trace))
    lo, (hi, bad_status) = top, after[0]
    for _ in range(20):  # bisection above the largest settled grid point, bounded
        if hi - lo <= tol_s:
            break
        mid = 0.5 * (lo + hi)
        st = status_at(config, list(overrides), mid, share, follow_predictor, criterion)
        trace.append((mid, st))
        if st == "settled":
            lo = mid
        else:
            hi, bad_status = mid, st
    return MarginResult(lo, hi, bad_status, tuple(sorted(trace)))
