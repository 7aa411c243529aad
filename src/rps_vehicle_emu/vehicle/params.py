"""Vehicle data as frozen pydantic models, units in the names. Values live in configs/vehicle.toml.

Plain attribute reads (``p.airframe.mass_kg``) are all the flight model does with them per step.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from rps_gcs.config_base import ConfigModel

G_MPS2 = 9.80665


class Airframe(ConfigModel):
    mass_kg: float = Field(gt=0)
    wing_area_m2: float = Field(gt=0)
    mean_chord_m: float = Field(gt=0)
    iyy_kgm2: float = Field(gt=0, description="pitch moment of inertia")
    elevator_limit_rad: float = Field(0.4363, gt=0, description="elevator travel, +- this (0.4363: 25 deg)")


class Atmosphere(ConfigModel):
    """Eq. (2): rho = rho0 * exp(-(H - H0)/Hs). Speed of sound from the ISA troposphere lapse."""

    rho0_kgpm3: float = Field(0.52517, gt=0, description="density at h0_m (ISA at 8000 m)")
    h0_m: float = Field(8000.0, ge=-1000.0, le=30000.0, description="reference altitude of rho0_kgpm3")
    scale_height_m: float = Field(8562.0, gt=0, description="Hs of eq. (2); 8562 fits ISA density between 7 and 9 km")
    sea_level_temp_k: float = Field(288.15, ge=150.0, le=350.0)
    lapse_rate_kpm: float = Field(0.0065, ge=0, le=0.02, description="temperature lapse [K/m]")


class Aero(ConfigModel):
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


class CasGains(ConfigModel):
    """delta_e = k_q * (k_alpha * (integral(k_ny*(n_yc - n_y)) - alpha) - q)  (Section IV)."""

    k_ny: float = 0.15
    k_alpha: float = 4.1729
    k_q: float = -0.3738


class SpeedHold(ConfigModel):
    """Eq. (1) has no thrust term; we add a PI autothrottle with a first-order engine lag
    acting along the flight path (thrust's contribution to lift is neglected)."""

    enabled: bool = True
    kp_per_s: float = Field(0.6, ge=0, le=100.0)
    ki_per_s2: float = Field(0.08, ge=0, le=100.0)
    engine_lag_s: float = Field(0.5, gt=0)
    thrust_max_n: float = Field(150000.0, gt=0)


class InitialCondition(ConfigModel):
    V_mps: float = Field(246.0, ge=50.0, le=1000.0, description="airspeed at the trim the flight starts from")
    H_m: float = Field(8000.0, ge=0, le=20000.0, description="altitude at the start")
    gamma_rad: float = Field(0.0, ge=-1.0, le=1.0, description="flight-path angle at the start")


class CommandLimits(ConfigModel):
    """What the vehicle accepts as a total normal-load command (structural limits)."""

    n_yc_min_g: float = Field(-2.0, ge=-20.0, lt=1.0,
                              description="lowest load command the vehicle flies, total (not an increment over "
                                          "1 g) [g]: -2 is -2 g")
    n_yc_max_g: float = Field(8.0, gt=1.0, le=20.0,
                              description="highest load command the vehicle flies, total (not an increment over "
                                          "1 g) [g]: 8 is 8 g")


class VehicleParams(ConfigModel):
    airframe: Airframe
    aero: Aero
    cas: CasGains = Field(default_factory=CasGains)
    speed_hold: SpeedHold = Field(default_factory=SpeedHold)
    atmosphere: Atmosphere = Field(default_factory=Atmosphere)


class Disturbance(ConfigModel):
    """One unmodeled-dynamics term d_i = amplitude * sin(omega * t)."""

    amplitude: float = Field(0.0, ge=0, le=100.0, description="in the unit of the state's rate it disturbs")
    omega_radps: float = Field(0.0, ge=0, le=1000.0)


class Uncertainty(ConfigModel):
    """d_i of eq. (1) and Delta_i of eq. (3). Delta_i are fractions of the nominal coefficient
    (C_true = (1 + Delta) * C_nominal). ``mode = "random"`` draws each Delta uniformly in
    ±|value| from the run's seeded generator instead of using it as given."""

    enabled: bool = False
    mode: Literal["fixed", "random"] = Field(
        "fixed", description="random: each Delta drawn uniformly in +-|value| from the run's seeded generator")
    d_v_mps2: Disturbance = Field(default_factory=Disturbance)
    d_alpha_radps: Disturbance = Field(default_factory=Disturbance)
    d_gamma_radps: Disturbance = Field(default_factory=Disturbance)
    d_q_radps2: Disturbance = Field(default_factory=Disturbance)
    d_ny_g: Disturbance = Field(default_factory=Disturbance)
    delta_drag: float = Field(0.0, gt=-1.0, lt=1.0, description="fraction: C_true = (1 + delta) * C_nominal")
    delta_lift: float = Field(0.0, gt=-1.0, lt=1.0, description="fraction: C_true = (1 + delta) * C_nominal")
    delta_moment: float = Field(0.0, gt=-1.0, lt=1.0, description="fraction: C_true = (1 + delta) * C_nominal")


class JsbsimSpeedHold(ConfigModel):
    """PI autothrottle on true airspeed, acting on ``fcs/throttle-cmd-norm`` around its trim value
    (the engine's own spool dynamics are JSBSim's)."""

    enabled: bool = True
    kp_per_mps: float = Field(0.05, ge=0, le=10.0, description="throttle (0..1) per m/s of speed error")
    ki_per_mps_s: float = Field(0.01, ge=0, le=10.0, description="throttle (0..1) per m of integrated speed error")


class JsbsimWingsLevel(ConfigModel):
    """The paper's model is longitudinal; a 6-DoF aircraft left alone rolls (the C172P's propeller
    into a spiral within 10 s). A wings-level hold, ``fcs/aileron-cmd-norm`` = -(k_phi phi + k_p p),
    and a yaw damper on sideslip, ``fcs/rudder-cmd-norm`` = k_beta beta, keep the flight in the
    vertical plane the station assumes."""

    enabled: bool = True
    k_phi_per_rad: float = Field(2.0, ge=0, le=50.0, description="aileron command (norm) per rad of bank")
    k_p_per_radps: float = Field(0.5, ge=0, le=50.0, description="aileron command (norm) per rad/s of roll rate")
    k_beta_per_rad: float = Field(2.0, ge=0, le=50.0, description="rudder command (norm) per rad of sideslip")


class JsbsimPlant(ConfigModel):
    """A JSBSim aircraft (from the installed ``jsbsim`` package) flown by the paper's three-loop CAS
    (docs/jsbsim.md). The aircraft's own pitch FCS is bypassed where it has an override
    (``fcs/fbw-override``, the F-16's): the CAS drives the elevator itself."""

    aircraft: str = Field("f16", pattern=r"^[A-Za-z0-9_.-]+$", description="a model in jsbsim's aircraft/ folder")
    fdm_rate_hz: int = Field(100, ge=50, le=2000,
                             description="JSBSim's and the CAS's frame rate; must divide the plant rate")
    initial: InitialCondition = Field(default_factory=InitialCondition, description="the trim point")
    limits: CommandLimits = Field(default_factory=CommandLimits)
    cas: CasGains = Field(default_factory=CasGains, description="the paper's gains by default")
    speed_hold: JsbsimSpeedHold = Field(default_factory=JsbsimSpeedHold)
    wings_level: JsbsimWingsLevel = Field(default_factory=JsbsimWingsLevel)
    elevator_neg_rad: float = Field(0.436, gt=0, le=1.0,
                                    description="elevator at fcs/elevator-cmd-norm = -1 (trailing edge up) [rad]")
    elevator_pos_rad: float = Field(0.436, gt=0, le=1.0,
                                    description="elevator at fcs/elevator-cmd-norm = +1 (trailing edge down) [rad]")
