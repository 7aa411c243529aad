"""The golden lockstep outputs: which runs, which signals, and how they are written.

Every case file rps-sim runs (configs/case*.toml, configs/jsbsim_f16_case*.toml) by each
variant below, on the reference engine (rps_sim.lockstep.run), short runs (the same overrides at
generation and in the test), a few key signals sampled at 5 Hz. ``python tests/sim/golden_cases.py``
writes tests/sim/golden/<case>.npz from the code as it stands: regenerate only when a change
to the simulated numbers is meant, and say so in the commit.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
CASES = ("case1", "case2", "case3_long", "case3_short")
JSBSIM_CASES = ("jsbsim_f16_case1", "jsbsim_f16_case2", "jsbsim_f16_case3_long", "jsbsim_f16_case3_short")
SHORT = ("sim.duration_s=6",)
DECIMATE = 10  # of the 50 Hz control ticks: 5 Hz
VARIANTS: dict[str, tuple[str, ...]] = {
    "spasm": (),
    "dsmc": ("controller.kind=dsmc",),
    "lqr": ("controller.kind=lqr",),
    "direct": ("controller.kind=direct",),
    "paper": ("predictor.kind=paper",),
    "history": ("predictor.kind=history",),
    "none": ("predictor.kind=none",),
    "smith": ("predictor.kind=smith",),
    "filtered_smith": ("predictor.kind=filtered_smith",),
    "paper_implicit": ("predictor.kind=paper_implicit",),
    "reference_load": ("controller.spasm.surface=reference_load",),
    "spasm_k_i": ("controller.spasm.k_i=0.5",),
    "measured": ("predictor.horizon=measured",),
    "pilot_model": ("pilot.source=model", "controller.kind=direct"),
}
JSBSIM_VARIANTS = ("spasm", "dsmc", "lqr")
TICK_SIGNALS = ("theta_pred_rad", "n_y_pred_g", "u_g", "lambda_hat", "s", "theta_c_rad")
TRUTH_SIGNALS = ("gamma_rad", "n_y_g", "alpha_rad", "V_mps")


def runs() -> list[tuple[str, str, tuple[str, ...]]]:
    """(case, variant, overrides) of every golden run."""
    out = [(c, v, SHORT + sets) for c in CASES for v, sets in VARIANTS.items()]
    out += [(c, v, SHORT + VARIANTS[v]) for c in JSBSIM_CASES for v in JSBSIM_VARIANTS]
    return out


def config(case: str, sets: tuple[str, ...]):
    from rps_sim.config import load_sim_config

    return load_sim_config(str(ROOT / "configs" / f"{case}.toml"), list(sets))


def signals(result) -> dict[str, np.ndarray]:
    """The golden signals of a run (lockstep's SimResult or the fast engine's), decimated."""
    out = {n: np.asarray(result.array(n), dtype=float)[::DECIMATE] for n in TICK_SIGNALS}
    out.update({n: np.asarray(result.truth_array(n), dtype=float)[::DECIMATE] for n in TRUTH_SIGNALS})
    return out


def write() -> None:
    from rps_sim import lockstep

    GOLDEN_DIR.mkdir(exist_ok=True)
    by_case: dict[str, dict[str, np.ndarray]] = {}
    for case, variant, sets in runs():
        sig = signals(lockstep.run(config(case, sets)))
        by_case.setdefault(case, {}).update({f"{variant}/{k}": v for k, v in sig.items()})
    for case, arrays in by_case.items():
        np.savez_compressed(GOLDEN_DIR / f"{case}.npz", **arrays)


if __name__ == "__main__":
    sys.exit(write())
