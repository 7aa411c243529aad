"""What the fast engine covers; anything else runs on the reference lockstep.run."""

from __future__ import annotations

import math

from rps_gcs.constants import G_MPS2
from rps_sim.config import SimConfig


def supports(cfg: SimConfig) -> str | None:
    """None when the fast engine simulates ``cfg`` exactly as lockstep.run does; else the reason."""
    f = cfg.file
    if f.vehicle.model not in ("nonlinear", "first_order"):
        return f"vehicle.model {f.vehicle.model!r}: only 'nonlinear' and 'first_order' have kernels"
    if f.controller.kind not in ("spasm", "lqr", "dsmc", "direct"):
        return f"controller.kind {f.controller.kind!r}: no kernel"
    if f.reference.preview not in ("hold", "now"):
        return f"reference.preview {f.reference.preview!r}: no kernel"
    if f.reference.profile.kind not in ("hold", "step", "doublet", "sweep"):
        return f"reference.profile.kind {f.reference.profile.kind!r}: no kernel"
    p = f.predictor  # history.transition's closed form needs A's diagonal entries distinct
    if math.isclose(G_MPS2 * math.sin(p.theta0_rad) / p.V_mps, -1.0 / p.T_bar_s, rel_tol=1e-6):
        return "predictor: g sin(theta0)/V equals -1/T_bar, the closed-form transition's one degenerate case"
    return None
