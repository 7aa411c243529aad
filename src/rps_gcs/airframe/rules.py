"""From an identified airframe to the station's model and gains: one documented rule.

The paper's design point (V = 246 m/s, T = 0.28 s, c = 15, eta = 5, k_s = 0.5, lambda in
[0.1, 0.4], gamma = 0.2; epsilon = 1.0 as this project flies it, docs/results.md) is kept
*dimensionless* and carried to another airframe:

- **Flight-path loop.** On the sliding surface s = c (theta - theta_c) + n_y = 0 the flight-path
  error decays as exp(-g c t / V): a time constant T_gamma = V / (g c). The paper's T_gamma is
  N = V / (g c T) = 5.97 plant lags. Keep N, with the lag the station must get around,
  T_eff = T_bar + vehicle_delay:  c = V / (g N T_eff).
- **Reaching law.** s is measured in g and scales with c for the same angle error, so eta and the
  boundary layer epsilon scale with c / c_paper; their ratio (the linear gain eta/epsilon + k_s
  on s, 5.5 in the paper's design) is unchanged, and so is k_s.
- **Lag estimate.** lambda_hat estimates T: its bounds keep the paper's ratio to T
  ([0.36, 1.43] T_bar) and it starts at the identified T_bar (the paper starts at 0, below its
  own lower bound, because it knew nothing; a profile knows T_bar).
- **Adaptation gain.** d(lambda_hat)/dt = -gamma s c Xi with s ~ c e and Xi ~ e / T_gamma: for the
  same relative adaptation speed per flight-path time constant, gamma scales with
  (T_bar / T_paper) (c_paper / c)^2.
- **Integral action** (SPASM's k_i, not in the paper): two equal roots of the error on s = 0,
  (V/g) e'' + c e' + c k_i e = 0, so k_i = g c / (4 V) = 1 / (4 T_gamma): the offset a load bias
  leaves (b (1 - 1/K) / c with the reaching gain K) is integrated out at the loop's own pace.
- **DSMC** (rps's law): on s = 0 its error obeys e'' + (g c / V) e' + (g k_i / V) e = 0, both roots at
  -1 rad/s at the paper's point (omega T = 0.28). Keep omega T_eff: c = 2 omega V / g,
  k_i = omega^2 V / g, and the reaching rate kappa scales as 1 / T_eff.
- **LQR** is not scaled: its weights have no dimensionless design point here, and the same
  weights on another airframe's model are a different loop. The loader refuses it with a profile.
- **Model and speed.** The predictor flies the identified V_trim and T_bar and predicts across
  the vehicle's own dead time as well as the uplink; the airspeed hold starts from the
  identified trim thrust and climb feed-forward.
"""

from __future__ import annotations

from dataclasses import dataclass

from rps_gcs.airframe.profile import AirframeProfile
from rps_gcs.constants import G_MPS2



@dataclass(frozen=True)
class DesignPoint:
    V_mps: float = 246.0
    T_s: float = 0.28
    c: float = 15.0
    eta: float = 5.0
    epsilon: float = 1.0
    k_s: float = 0.5
    lambda_min: float = 0.1
    lambda_max: float = 0.4
    gamma_adapt: float = 0.2
    dsmc_omega_radps: float = 1.0  # DsmcParams' defaults: c 50, k_i 25 at 246 m/s, kappa 4
    dsmc_kappa_per_s: float = 4.0

    @property
    def lags_per_flight_path_time_constant(self) -> float:
        return self.V_mps / (G_MPS2 * self.c * self.T_s)


PAPER = DesignPoint()


def derive_settings(profile: AirframeProfile, paper: DesignPoint = PAPER) -> dict:
    """The config keys the rule sets, as a nested table (merged under the user's overrides)."""
    T_eff = profile.T_bar_s + profile.vehicle_delay_s
    n = paper.lags_per_flight_path_time_constant
    c = profile.V_trim_mps / (G_MPS2 * n * T_eff)
    scale = c / paper.c
    T = profile.T_bar_s
    spasm = {
        "c": c, "eta": paper.eta * scale, "epsilon": paper.epsilon * scale, "k_s": paper.k_s,
        "lambda_min": T * paper.lambda_min / paper.T_s, "lambda_max": T * paper.lambda_max / paper.T_s,
        "lambda_initial": T, "gamma_adapt": paper.gamma_adapt * (T / paper.T_s) / scale ** 2,
        "k_i": G_MPS2 * c / (4.0 * profile.V_trim_mps),
    }
    omega = paper.dsmc_omega_radps * paper.T_s / T_eff
    V_over_g = profile.V_trim_mps / G_MPS2
    dsmc = {"c": 2.0 * omega * V_over_g, "k_i": omega ** 2 * V_over_g,
            "kappa": paper.dsmc_kappa_per_s * paper.T_s / T_eff}
    return {
        "predictor": {"V_mps": profile.V_trim_mps, "T_bar_s": T, "vehicle_delay_s": profile.vehicle_delay_s},
        "controller": {"spasm": spasm, "dsmc": dsmc},
        "adapter": {"speed_hold_trim": "config",
                    "speed_hold": {"V_trim_mps": profile.V_trim_mps, "trim_thrust": profile.trim_thrust,
                                   "k_climb": profile.k_climb}},
    }
