"""Exponential atmosphere of eq. (2) and the speed of sound (for Mach)."""

from __future__ import annotations

import math

from rps_vehicle_emu.vehicle.params import Atmosphere

GAMMA_AIR = 1.4
R_AIR_JPKGK = 287.053


def density_kgpm3(atm: Atmosphere, altitude_m: float) -> float:
    return atm.rho0_kgpm3 * math.exp(-(altitude_m - atm.h0_m) / atm.scale_height_m)


def speed_of_sound_mps(atm: Atmosphere, altitude_m: float) -> float:
    temp_k = max(atm.sea_level_temp_k - atm.lapse_rate_kpm * min(altitude_m, 11000.0), 150.0)
    return math.sqrt(GAMMA_AIR * R_AIR_JPKGK * temp_k)
