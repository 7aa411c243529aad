"""Conditional integration, the anti-windup SPASM's and DSMC's integrals share (pure)."""

from __future__ import annotations


def pushes_past_limit(u_g: float, error_rad: float, u_min_g: float, u_max_g: float) -> bool:
    """The unlimited command sits beyond a limit and the angle error (theta - theta_c) asks for
    more of the same: integrating it now would wind the integral up."""
    return (u_g > u_max_g and error_rad < 0) or (u_g < u_min_g and error_rad > 0)
