"""A JSBSim aircraft as the plant, behind the same interface as ``Vehicle`` (docs/jsbsim.md).

JSBSim (its FGFDMExec, deterministic) integrates the 6-DoF aircraft; rps adds around it what our
own model has: the paper's three-loop CAS turning n_yc into elevator, a PI autothrottle for the
speed hold, trim at the configured point, the uncertainties. Time is the integer plant-step count
(``advance``); JSBSim and the CAS run every ``plant_rate_hz / fdm_rate_hz`` plant steps, like a
digital flight computer at ``fdm_rate_hz`` sampling the command at the start of its frame. A
sample is the state at the last frame, stamped with that frame's time.

``n_y`` is the load factor normal to the velocity in the plane of symmetry, from JSBSim's
non-gravitational forces: n_y = (F_x sin(alpha) - F_z cos(alpha)) / (m g_local), the quantity for
which d(gamma)/dt = g (n_y - cos(gamma)) / V holds, as in eqs. (1)-(3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rps_vehicle_emu.vehicle.jsbsim_model import load_fdm
from rps_vehicle_emu.vehicle.model import ResolvedUncertainty
from rps_vehicle_emu.vehicle.params import JsbsimPlant
from rps_vehicle_emu.vehicle.trim import TrimError
from rps_vehicle_emu.vehicle.vehicle import VehicleSample

FT_M = 0.3048
LBF_N = 4.4482216152605
SLUG_KG = 14.59390294
PSF_PA = 47.880259
TRIM_LONGITUDINAL = 0  # simulation/do_simple_trim: FGTrim's tLongitudinal (udot, wdot, qdot)
READ = ("velocities/vt-fps", "aero/alpha-rad", "flight-path/gamma-rad", "velocities/q-rad_sec", "position/h-sl-ft",
        "attitude/theta-rad", "forces/fbx-total-lbs", "forces/fbz-total-lbs", "inertia/mass-slugs",
        "accelerations/gravity-ft_sec2", "fcs/elevator-pos-rad", "propulsion/engine/thrust-lbs", "velocities/mach",
        "attitude/phi-rad", "velocities/p-rad_sec", "aero/beta-rad")
WRITE = ("fcs/elevator-cmd-norm", "fcs/throttle-cmd-norm", "rps/axial-lbs", "rps/normal-lbs", "rps/pitch-lbsft",
         "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm")


def _node(pm, path: str, aircraft: str, create: bool = False):
    """A JSBSim property node; a model without it is said by name (get_node returns None)."""
    node = pm.get_node(path, create)
    if node is None:
        raise ValueError(f"JSBSim aircraft {aircraft!r} has no property {path!r}")
    return node


class JsbsimVehicle:
    """``sample()``, ``command(n_yc)``, ``advance(steps)``, ``dt_s``, ``steps``, ``t_s`` as ``Vehicle``;
    ``x`` is (V, alpha, gamma, q, H), the first five states of the nonlinear model, what the
    emulator reads; ``trim`` the trimmed point (a ``JsbsimTrim``)."""

    def __init__(self, plant: JsbsimPlant, unc: ResolvedUncertainty, plant_rate_hz: int, t0_s: float = 0.0):
        ratio = plant_rate_hz / plant.fdm_rate_hz
        if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f"fdm_rate_hz ({plant.fdm_rate_hz}) must divide plant_rate_hz ({plant_rate_hz})")
        self.plant, self.uncertainty = plant, unc
        self.dt_s, self.frame_dt_s, self._ratio = 1.0 / plant_rate_hz, 1.0 / plant.fdm_rate_hz, round(ratio)
        self.t0_s, self.steps, self.frames = t0_s, 0, 0
        self.fdm = load_fdm(plant.aircraft, self.frame_dt_s)
        pm = self.fdm.get_property_manager()
        self._get = [_node(pm, p, plant.aircraft).get_double_value for p in READ]
        self._set = [_node(pm, p, plant.aircraft, create=True).set_double_value for p in WRITE]
        self.trim = trim_jsbsim(self.fdm, plant, unc)
        self._read()
        self.mass_kg = self._raw[8] * SLUG_KG
        self.iyy_kgm2 = self.fdm["inertia/iyy-slugs_ft2"] * SLUG_KG * FT_M ** 2
        cas = plant.cas
        self.z_cas = self.trim.alpha_rad + self.trim.elevator_rad / (cas.k_q * cas.k_alpha)
        self.ev_int_m = 0.0
        self.n_yc_g = self.trim.n_y_g
        self.throttle = self.trim.throttle_norm
        self.sensors = JsbsimSensors(self)

    @property
    def t_s(self) -> float:
        return self.t0_s + self.steps * self.dt_s

    @property
    def frame_t_s(self) -> float:
        return self.t0_s + self.frames * self.frame_dt_s

    def command(self, n_yc_g: float) -> None:
        if not math.isfinite(n_yc_g):
            raise ValueError(f"n_yc must be finite, got {n_yc_g!r}")
        self.n_yc_g = n_yc_g

    def advance(self, n_steps: int = 1) -> None:
        """``n_steps`` plant steps; a frame runs on each step that is a multiple of the ratio."""
        due = (self.steps + n_steps) // self._ratio - self.steps // self._ratio
        self.steps += n_steps
        for _ in range(due):
            self._frame()

    def _read(self) -> None:
        r = self._raw = [g() for g in self._get]
        a = r[1]
        self.V_mps, self.alpha_rad, self.gamma_rad, self.q_radps, self.H_m = r[0] * FT_M, a, r[2], r[3], r[4] * FT_M
        self.n_y_body_g = (r[6] * math.sin(a) - r[7] * math.cos(a)) / (r[8] * r[9])

    def _d(self, i: int, t: float) -> float:
        amp, w = self.uncertainty.d[i]
        return amp * math.sin(w * t) if self.uncertainty.enabled else 0.0

    def _frame(self) -> None:
        """One CAS + autothrottle + JSBSim frame from ``frame_t_s``, the command held since its start."""
        t, h, p = self.frame_t_s, self.frame_dt_s, self.plant
        cas, sh = p.cas, p.speed_hold
        s_axial, s_normal, s_pitch = self._set[2:5]
        s_axial(self.mass_kg * self._d(0, t) / LBF_N)
        s_normal(self.mass_kg * self.V_mps * self._d(2, t) / LBF_N)
        s_pitch(self.iyy_kgm2 * self._d(3, t) / (LBF_N * FT_M))
        n_meas = self.n_y_body_g + self._d(4, t)
        de = cas.k_q * (cas.k_alpha * (self.z_cas - self.alpha_rad) - self.q_radps)
        de = max(-p.elevator_neg_rad, min(p.elevator_pos_rad, de))
        self._set[0](de / (p.elevator_neg_rad if de < 0.0 else p.elevator_pos_rad))
        self.z_cas += h * cas.k_ny * (self.n_yc_g - n_meas)
        if sh.enabled:
            ev = self.trim.V_mps - self.V_mps
            self.ev_int_m += h * ev
            self.throttle = min(1.0, max(0.0, self.trim.throttle_norm + sh.kp_per_mps * ev
                                         + sh.ki_per_mps_s * self.ev_int_m))
            self._set[1](self.throttle)
        wl = p.wings_level
        if wl.enabled:
            r = self._raw
            self._set[5](max(-1.0, min(1.0, -(wl.k_phi_per_rad * r[13] + wl.k_p_per_radps * r[14]))))
            self._set[6](max(-1.0, min(1.0, wl.k_beta_per_rad * r[15])))
        self.fdm.run()
        self.frames += 1
        self._read()

    @property
    def x(self) -> tuple[float, float, float, float, float]:
        return self.V_mps, self.alpha_rad, self.gamma_rad, self.q_radps, self.H_m

    def sample(self) -> VehicleSample:
        r, t = self._raw, self.frame_t_s
        return VehicleSample(t, self.V_mps, self.alpha_rad, self.gamma_rad, self.q_radps, self.H_m, r[5],
                             self.n_y_body_g + self._d(4, t), r[10], r[11] * LBF_N, self.n_yc_g, r[12])

    def is_finite(self) -> bool:
        return all(math.isfinite(v) for v in self._raw)


class JsbsimSensors:
    """What the emulator's sensors read (emu/telemetry.py ``ModelSensors``' interface), from JSBSim's
    state at the last frame, which is what ``sample()`` reports."""

    def __init__(self, vehicle: JsbsimVehicle):
        self.vehicle = vehicle

    def specific_force_body_mps2(self, s: VehicleSample) -> tuple[float, float, float]:
        """Accelerometer at the c.g., body FRD [m/s^2]: JSBSim's non-gravitational forces / mass."""
        fdm, m_slug = self.vehicle.fdm, self.vehicle._raw[8]  # the mass now (fuel burns)
        fx, fy, fz = (fdm[f"forces/fb{a}-total-lbs"] / m_slug * FT_M for a in "xyz")
        return fx, fy, fz

    def air_data(self, s: VehicleSample) -> tuple[float, float, float]:
        """(static pressure hPa, dynamic pressure hPa, temperature degC) of JSBSim's atmosphere."""
        fdm = self.vehicle.fdm
        return (fdm["atmosphere/P-psf"] * PSF_PA / 100.0, fdm["aero/qbar-psf"] * PSF_PA / 100.0,
                fdm["atmosphere/T-R"] * 5.0 / 9.0 - 273.15)

    def throttle_fraction(self, s: VehicleSample) -> float:
        return self.vehicle.throttle


@dataclass(frozen=True)
class JsbsimTrim:
    """The trimmed point, and the residual body accelerations (u-dot, w-dot [m/s^2], q-dot
    [rad/s^2]) JSBSim's trim left."""

    V_mps: float
    alpha_rad: float
    elevator_rad: float
    throttle_norm: float
    n_y_g: float
    residuals: tuple[float, float, float]


def trim_jsbsim(fdm, plant: JsbsimPlant, unc: ResolvedUncertainty, own_fcs: bool = False) -> JsbsimTrim:
    """FGTrim (longitudinal: throttle, alpha, pitch trim) at the configured V, H, gamma with the
    aircraft's own pitch FCS bypassed and the Deltas already acting (it trims on its true
    coefficients, as ``trim.trim`` does); then the pitch trim is moved into the elevator command,
    which the CAS owns from here on. ``own_fcs``: trim with the aircraft's FCS in the loop and
    leave it there (bench/jsbsim_fidelity.py measures the F-16's own pitch law that way)."""
    ic = plant.initial
    fdm["ic/h-sl-ft"] = ic.H_m / FT_M
    fdm["ic/vt-fps"] = ic.V_mps / FT_M
    fdm["ic/gamma-deg"] = math.degrees(ic.gamma_rad)
    for name, value in (("rps/delta-drag", unc.delta_drag), ("rps/delta-lift", unc.delta_lift),
                        ("rps/delta-moment", unc.delta_moment)):
        fdm[name] = value if unc.enabled else 0.0
    fdm["fcs/fbw-override"] = 0.0 if own_fcs else 1.0  # the F-16's direct elevator path; inert elsewhere
    if not fdm.run_ic():
        raise TrimError(f"JSBSim refused the initial condition V={ic.V_mps} m/s, H={ic.H_m} m")
    fdm["propulsion/set-running"] = -1
    try:
        fdm["simulation/do_simple_trim"] = TRIM_LONGITUDINAL
    except Exception as e:  # jsbsim.TrimFailureError
        raise TrimError(f"JSBSim's {plant.aircraft} does not trim at V={ic.V_mps} m/s, H={ic.H_m} m: {e}") from e
    de = fdm["fcs/elevator-pos-rad"]
    if not own_fcs:
        fdm["fcs/pitch-trim-cmd-norm"] = 0.0
        fdm["fcs/elevator-cmd-norm"] = de / (plant.elevator_neg_rad if de < 0.0 else plant.elevator_pos_rad)
    a = fdm["aero/alpha-rad"]
    n_y = (fdm["forces/fbx-total-lbs"] * math.sin(a) - fdm["forces/fbz-total-lbs"] * math.cos(a)) / (
        fdm["inertia/mass-slugs"] * fdm["accelerations/gravity-ft_sec2"])
    residuals = (fdm["accelerations/udot-ft_sec2"] * FT_M, fdm["accelerations/wdot-ft_sec2"] * FT_M,
                 fdm["accelerations/qdot-rad_sec2"])
    return JsbsimTrim(fdm["velocities/vt-fps"] * FT_M, a, de, fdm["fcs/throttle-cmd-norm"], n_y, residuals)
