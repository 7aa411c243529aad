"""controller ``direct``: no station loop, a stand-in for a pilot flying n_yc on the displayed
error, a proportional gain on it plus the load the reference's rate needs."""

from __future__ import annotations

from typing import NamedTuple

from rps_gcs.constants import G_MPS2


class DirectGains(NamedTuple):
    V_over_g_s: float
    gain_g_per_rad: float  # controller.direct_gain_g_per_rad

    @classmethod
    def of(cls, V_mps: float, gain_g_per_rad: float) -> "DirectGains":
        return cls(V_mps / G_MPS2, gain_g_per_rad)


def direct_step(g: DirectGains, theta_hat: float, theta_c: float, theta_c_dot: float) -> float:
    """u (unlimited). Arithmetic only (the fast engine compiles it: rps_sim.fast.laws)."""
    return g.V_over_g_s * theta_c_dot + g.gain_g_per_rad * (theta_c - theta_hat)
