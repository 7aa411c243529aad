"""What a pilot-model run measures: tracking error against the pilot's task and whether the
pilot-vehicle loop went into a pilot-induced oscillation (PIO).

- ``iae_rad_s``: ∫|target − γ_true| dt over the run (the target is the pilot's task: the
  profile through the prefilter; γ the vehicle's true flight-path angle).
- ``settled_pp_rad``: the peak-to-peak of that error over the last ``SETTLED_WINDOW_S`` of the
  run, when the manoeuvre is long over (the prefiltered step is within 0.1 % of its value
  after 10 s): what is left is the loop's own oscillation.
- ``pio``: ``settled_pp_rad`` larger than ``PIO_FRACTION`` of the manoeuvre's amplitude, or the
  run left the envelope. The fraction is a choice; the bench (bench/pilot_delay.py) shows that
  settled loops leave well under 5 % and oscillating ones well over 25 %, so the onset delay
  it finds is the same for any fraction in that range (docs/results.md).
"""

from __future__ import annotations

import numpy as np

SETTLED_WINDOW_S = 10.0
PIO_FRACTION = 0.10


def pilot_metrics(result) -> dict:
    t = result.array("t_s")
    target = np.asarray(result.pilot_target_rad, dtype=float)
    gamma = result.truth_array("gamma_rad")
    n = min(len(t), len(target), len(gamma))
    t, target, gamma = t[:n], target[:n], gamma[:n]
    err = target - gamma
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    settled = err[t >= t[-1] - SETTLED_WINDOW_S] if n else err
    pp = float(np.ptp(settled)) if len(settled) else float("nan")
    amplitude = abs(result.config.file.reference.profile.amplitude_rad)
    stopped = result.stopped_early
    return {
        "iae_rad_s": float(np.sum(np.abs(err)) * dt),
        "settled_pp_rad": pp,
        "pio": bool(stopped is not None or not np.isfinite(pp) or pp > PIO_FRACTION * amplitude),
        "stopped_early": stopped,
        "duration_s": float(t[-1]) if n else 0.0,
    }
