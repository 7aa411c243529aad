"""make_dynamics inlines coefficients() and the atmosphere into the RK4 hot path for speed.
This test keeps the two from drifting apart: over many random states, commands, times and
uncertainty sets, the inlined derivative equals eqs. (1)-(3) assembled from coefficients(),
cas_elevator_rad() and the atmosphere functions (to 1e-12 relative; in practice bit for bit)."""

import math

import numpy as np
import pytest

from rps_vehicle_emu.config import load_airframe
from rps_vehicle_emu.vehicle.atmosphere import density_kgpm3, speed_of_sound_mps
from rps_vehicle_emu.vehicle.model import (ALPHA, EV_INT, GAMMA, H, Q, THRUST, V, ResolvedUncertainty,
                                           SpeedReference, cas_elevator_rad, coefficients, make_dynamics,
                                           scaled_aero)
from rps_gcs.constants import G_MPS2
from rps_vehicle_emu.vehicle.params import Aero, SpeedHold, VehicleParams

N_DRAWS = 2000


def reference_derivative(p: VehicleParams, unc: ResolvedUncertainty, ref: SpeedReference, t: float,
                         x: list[float], n_yc: float) -> list[float]:
    """Eqs. (1)-(3) written out from the readable pieces (docs/paper.md), no inlining."""
    a = scaled_aero(p.aero, unc)
    af = p.airframe
    de = cas_elevator_rad(p, x)
    mach = x[V] / speed_of_sound_mps(p.atmosphere, x[H])
    cl, cd, cm = coefficients(a, x[ALPHA], de, mach)
    qbar_s = 0.5 * density_kgpm3(p.atmosphere, x[H]) * x[V] * x[V] * af.wing_area_m2
    lift, drag = qbar_s * cl, qbar_s * cd
    v_dot = (x[THRUST] - drag) / af.mass_kg - G_MPS2 * math.sin(x[GAMMA])
    alpha_dot = -lift / (af.mass_kg * x[V]) + x[Q] + G_MPS2 * math.cos(x[GAMMA]) / x[V]
    gamma_dot = lift / (af.mass_kg * x[V]) - G_MPS2 * math.cos(x[GAMMA]) / x[V]
    q_dot = qbar_s * af.mean_chord_m * cm / af.iyy_kgm2
    n_y = lift / (af.mass_kg * G_MPS2)
    if unc.enabled:
        (dva, dvw), (daa, daw), (dga, dgw), (dqa, dqw), (dna, dnw) = unc.d
        v_dot += dva * math.sin(dvw * t)
        alpha_dot += daa * math.sin(daw * t)
        gamma_dot += dga * math.sin(dgw * t)
        q_dot += dqa * math.sin(dqw * t)
        n_y += dna * math.sin(dnw * t)
    ev_err = ref.v_ref_mps - x[V]
    sh = p.speed_hold
    thrust_dot = 0.0
    if sh.enabled:
        f_cmd = (ref.thrust_trim_n + af.mass_kg * G_MPS2 * (math.sin(x[GAMMA]) - math.sin(ref.gamma_trim_rad))
                 + af.mass_kg * (sh.kp_per_s * ev_err + sh.ki_per_s2 * x[EV_INT]))
        thrust_dot = (min(max(f_cmd, 0.0), sh.thrust_max_n) - x[THRUST]) / sh.engine_lag_s
    return [v_dot, alpha_dot, gamma_dot, q_dot, x[V] * math.sin(x[GAMMA]), p.cas.k_ny * (n_yc - n_y),
            thrust_dot, ev_err]


def random_aero(rng, nominal: Aero) -> Aero:
    """Every coefficient nonzero (vehicle.toml sets half of them to 0, where a swapped or
    dropped term would not show): the nominal value scaled by 0.5..1.5, plus up to +-0.05."""
    return Aero(**{k: float(v * rng.uniform(0.5, 1.5) + rng.uniform(-0.05, 0.05)) for k, v in vars(nominal).items()})


def random_uncertainty(rng) -> ResolvedUncertainty:
    if rng.random() < 0.2:
        return ResolvedUncertainty.none()
    d = tuple((float(rng.uniform(-0.1, 0.1)), float(rng.uniform(0.0, 2.0))) for _ in range(5))
    return ResolvedUncertainty(True, d, *(float(v) for v in rng.uniform(-0.5, 0.5, 3)))


def random_state(rng) -> list[float]:
    """Across the envelope: both sides of the tropopause (11 km), elevator inside and at its
    limit (z_cas far from alpha), thrust below, inside and above the engine's range."""
    lo = [80.0, -0.3, -0.6, -1.0, 0.0, -0.5, -1e4, -200.0]
    hi = [450.0, 0.4, 0.6, 1.0, 16000.0, 0.6, 2.5e5, 200.0]
    return [float(v) for v in rng.uniform(lo, hi)]


@pytest.mark.parametrize("hold", [True, False])
def test_the_inlined_derivative_equals_the_one_built_from_coefficients(configs_dir, hold):
    base = load_airframe(configs_dir / "vehicle.toml").params
    speed_hold = base.speed_hold if hold else SpeedHold(enabled=False)
    assert speed_hold.enabled is hold
    rng = np.random.default_rng(20261214)
    worst = 0.0
    for _ in range(N_DRAWS // 20):  # a fresh coefficient set, uncertainty and speed reference every 20 draws
        p = VehicleParams(airframe=base.airframe, aero=random_aero(rng, base.aero), cas=base.cas,
                          speed_hold=speed_hold, atmosphere=base.atmosphere)
        unc = random_uncertainty(rng)
        ref = SpeedReference(float(rng.uniform(150.0, 350.0)), float(rng.uniform(0.0, 1.5e5)),
                             float(rng.uniform(-0.3, 0.3)))
        f = make_dynamics(p, unc, ref)
        for _ in range(20):
            x, t, n_yc = random_state(rng), float(rng.uniform(0.0, 200.0)), float(rng.uniform(-4.0, 9.0))
            got, want = np.array(f(t, x, n_yc)), np.array(reference_derivative(p, unc, ref, t, x, n_yc))
            # relative to each component's size, floored by the terms it is a difference of
            scale = np.maximum(np.abs(want), 1e-9 * (1.0 + np.abs(x)))
            worst = max(worst, float(np.max(np.abs(got - want) / scale)))
    assert worst <= 1e-12, worst
