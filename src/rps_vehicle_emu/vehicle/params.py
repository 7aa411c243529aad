"""Vehicle data as frozen dataclasses, units in the names. Values live in configs/vehicle.toml."""

from __future__ import annotations

from dataclasses import dataclass, field

G_MPS2 = 9.80665


@dataclass(frozen=True)
class Airframe:
    mass_kg: float
    wing_area_m2: float
    mean_chord_m: float
    iyy_kgm2: float
    elevator_limit_rad: float = 0.4363  # ±25 deg

    def validate(self) -> None:
        for name in ("mass_kg", "wing_area_m2", "mean_chord_m", "iyy_kgm2", "elevator_limit_rad"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: must be > 0")


@dataclass(frozen=True)
class Atmosphere:
    """Eq. (2): rho = rho0 * exp(-(H - H0)/Hs). Speed of sound from the ISA troposphere lapse."""

    rho0_kgpm3: float = 0.52517  # ISA at 8000 m
    h0_m: float = 8000.0
    scale_height_m: float = 8562.0  # fits ISA density between 7 and 9 km
    sea_level_temp_k: float = 288.15
    lapse_rate_kpm: float = 0.0065

    def validate(self) -> None:
        if self.rho0_kgpm3 <= 0:
            raise ValueError("rho0_kgpm3: must be > 0")
        if self.scale_height_m <= 0:
            raise ValueError("scale_height_m: must be > 0")
        if not -1000.0 <= self.h0_m <= 30000.0:
            raise ValueError(f"h0_m: must lie in [-1000, 30000] m, got {self.h0_m}")
        if not 150.0 <= self.sea_level_temp_k <= 350.0:
            raise ValueError(f"sea_level_temp_k: must lie in [150, 350] K, got {self.sea_level_temp_k}")
        if not 0.0 <= self.lapse_rate_kpm <= 0.02:
            raise ValueError(f"lapse_rate_kpm: must lie in [0, 0.02] K/m, got {self.lapse_rate_kpm}")


@dataclass(frozen=True)
class Aero:
    """Coefficients of eq. (3), per rad. Names follow C_X^{term}: ``cl_ma_alpha`` is C_L^{Ma·α}."""

    cd_0: float = 0.0
    cd_alpha: float = 0.0
    cd_de: float = 0.0
    cd_ma: float = 0.0
    cd_ma_alpha: float = 0.0
    cd_ma_de: float = 0.0
    cd_ma2: float = 0.0
    cl_0: float = 0.0
    cl_alpha: float = 0.0
    cl_de: float = 0.0
    cl_ma: float = 0.0
    cl_alpha2: float = 0.0
    cl_alpha_de: float = 0.0
    cl_ma_alpha: float = 0.0
    cl_ma_de: float = 0.0
    cm_0: float = 0.0
    cm_alpha: float = 0.0
    cm_de: float = 0.0
    cm_alpha2: float = 0.0
    cm_alpha_de: float = 0.0
    cm_ma_alpha: float = 0.0
    cm_ma_de: float = 0.0


@dataclass(frozen=True)
class CasGains:
    """delta_e = k_q * (k_alpha * (integral(k_ny*(n_yc - n_y)) - alpha) - q)  (Section IV)."""

    k_ny: float = 0.15
    k_alpha: float = 4.1729
    k_q: float = -0.3738


@dataclass(frozen=True)
class SpeedHold:
    """Eq. (1) has no thrust term; we add a PI autothrottle with a first-order engine lag
    acting along the flight path (thrust's contribution to lift is neglected)."""

    enabled: bool = True
    kp_per_s: float = 0.6
    ki_per_s2: float = 0.08
    engine_lag_s: float = 0.5
    thrust_max_n: float = 150000.0

    def validate(self) -> None:
        if self.engine_lag_s <= 0:
            raise ValueError("engine_lag_s: must be > 0")
        for name in ("kp_per_s", "ki_per_s2"):
            if not 0.0 <= getattr(self, name) <= 100.0:
                raise ValueError(f"{name}: must lie in [0, 100]")
        if self.thrust_max_n <= 0:
            raise ValueError("thrust_max_n: must be > 0")


@dataclass(frozen=True)
class VehicleParams:
    airframe: Airframe
    aero: Aero
    cas: CasGains = field(default_factory=CasGains)
    speed_hold: SpeedHold = field(default_factory=SpeedHold)
    atmosphere: Atmosphere = field(default_factory=Atmosphere)


@dataclass(frozen=True)
class Disturbance:
    """One unmodeled-dynamics term d_i = amplitude * sin(omega * t)."""

    amplitude: float = 0.0
    omega_radps: float = 0.0

    def validate(self) -> None:
        if not 0.0 <= self.amplitude <= 100.0:
            raise ValueError(f"amplitude: must lie in [0, 100], got {self.amplitude}")
        if not 0.0 <= self.omega_radps <= 1000.0:
            raise ValueError(f"omega_radps: must lie in [0, 1000] rad/s, got {self.omega_radps}")


@dataclass(frozen=True)
class Uncertainty:
    """d_i of eq. (1) and Delta_i of eq. (3). Delta_i are fractions of the nominal coefficient
    (C_true = (1 + Delta) * C_nominal). ``mode = "random"`` draws each Delta uniformly in
    ±|value| from the run's seeded generator instead of using it as given."""

    enabled: bool = False
    mode: str = "fixed"
    d_v_mps2: Disturbance = field(default_factory=Disturbance)
    d_alpha_radps: Disturbance = field(default_factory=Disturbance)
    d_gamma_radps: Disturbance = field(default_factory=Disturbance)
    d_q_radps2: Disturbance = field(default_factory=Disturbance)
    d_ny_g: Disturbance = field(default_factory=Disturbance)
    delta_drag: float = 0.0
    delta_lift: float = 0.0
    delta_moment: float = 0.0

    def validate(self) -> None:
        if self.mode not in ("fixed", "random"):
            raise ValueError("mode: must be 'fixed' or 'random'")
        for name in ("delta_drag", "delta_lift", "delta_moment"):
            if abs(getattr(self, name)) >= 1.0:
                raise ValueError(f"{name}: must be a fraction in (-1, 1)")
