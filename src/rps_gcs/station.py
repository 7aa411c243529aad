"""The station's control step, I/O-free: telemetry in, command out, every internal exposed.

Both the lockstep simulation and the rps-gcs process drive this one object, so what is
measured in simulation is what flies.

The station knows how old its information is. A sample's age is station-now minus its
measurement time (the vehicle's stamp moved onto the station clock by TIMESYNC), whichever horizon
the predictor uses; a sample older than ``max_sample_age_s`` never drives a command (the tick holds
level 1 g, ``stale`` set), and a measured horizon longer than the predictor's ``max_horizon_s`` is
never flown. The simulators leave the age bound off (``None``): their telemetry is never late by
the station's own fault, and a delay-margin sweep must see the loop, not the bound.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

from rps_gcs.config.schema import ControllerConfig, PredictorConfig, ReferenceConfig
from rps_gcs.control.aims import Aims
from rps_gcs.control.direct import DirectGains, direct_step
from rps_gcs.control.dsmc import Dsmc
from rps_gcs.control.lqr import Lqr
from rps_gcs.control.spasm import Spasm
from rps_gcs.pilot.reference import Prefilter, ProfileGains, profile_command
from rps_gcs.prediction.factory import make_predictor
from rps_gcs.prediction.history import CommandHistory
from rps_gcs.prediction.implicit import ImplicitPredictor, solve_fixed_point
from rps_gcs.prediction.linear_model import LinearModel
from rps_gcs.prediction.predictor import Prediction


@dataclass(frozen=True)
class Telemetry:
    """One vehicle sample as the station sees it. ``n_y_g`` is the *total* load factor."""

    t_meas_s: float  # vehicle timestamp (station clock, after any offset correction)
    t_arrival_s: float  # station receive time
    theta_rad: float  # flight-path angle gamma
    n_y_g: float


@dataclass(frozen=True)
class LinkEstimate:
    """The link as the station measures it (TIMESYNC and timestamps)."""

    valid: bool
    uplink_s: float
    downlink_s: float
    rtt_s: float
    suspect: str = ""  # why the estimate is not to be trusted (inconsistent, over its bound); "" when it is


@dataclass(frozen=True)
class StationTick:
    t_s: float
    theta_ref_rad: float  # prefiltered reference now
    theta_c_rad: float  # reference used by the controller (previewed)
    theta_c_dot_radps: float
    raw_command_rad: float
    theta_delayed_rad: float  # latest telemetry
    n_y_delayed_g: float  # incremental
    telemetry_age_s: float
    theta_pred_rad: float
    n_y_pred_g: float
    horizon_s: float
    s: float
    lambda_hat: float
    u_unlimited_g: float
    u_g: float  # incremental, limited; the vehicle gets 1 + u_g
    non_finite: bool = False  # an input or the prediction was NaN/inf this tick: level 1 g commanded
    sample_age_s: float = math.nan  # the newest sample's age on the vehicle's clock (now - t_meas)
    stale: bool = False  # that sample was older than the bound, or the horizon over its bound: level 1 g


class Station:
    def __init__(self, controller: ControllerConfig, predictor: PredictorConfig, reference: ReferenceConfig,
                 control_rate_hz: float, assumed_uplink_s: float, assumed_downlink_s: float,
                 max_sample_age_s: float | None = None):
        self.dt_s = 1.0 / control_rate_hz
        self.max_sample_age_s = max_sample_age_s  # None: no bound (the simulators)
        self.max_horizon_s = predictor.max_horizon_s  # a measured horizon above it is not flown
        self.ctrl_cfg = controller
        self.ref_cfg = reference
        self.model = LinearModel.paper(predictor.V_mps, predictor.T_bar_s, predictor.theta0_rad)
        self.uplink_s = assumed_uplink_s
        self.downlink_s = assumed_downlink_s
        self.vehicle_delay_s = predictor.vehicle_delay_s  # the command acts this long after it arrives
        vd = self.vehicle_delay_s
        self.predictor = make_predictor(predictor.kind, self.model, assumed_uplink_s + assumed_downlink_s + vd,
                                        assumed_uplink_s + vd)
        self.history = CommandHistory(0.0, keep_s=max(5.0, 4 * (assumed_uplink_s + assumed_downlink_s)))
        self.prefilter = Prefilter(reference.prefilter, self.dt_s)
        self.profile = ProfileGains.of(reference.profile)
        self.direct = DirectGains.of(self.model.V_mps, controller.direct_gain_g_per_rad)
        self.spasm = (Spasm(controller.spasm, self.model, controller.n_yc_min_g, controller.n_yc_max_g)
                      if controller.kind == "spasm" else None)
        self.lqr = Lqr(controller.lqr, self.model) if controller.kind == "lqr" else None
        self.dsmc = (Dsmc(controller.dsmc, self.model, controller.n_yc_min_g, controller.n_yc_max_g)
                     if controller.kind == "dsmc" else None)
        self.latest: Telemetry | None = None
        self.aims = Aims()
        self.measured_horizon = predictor.horizon == "measured"
        self.last_raw_rad = 0.0  # the last finite pilot command (a NaN stick keeps it)
        self.non_finite_ticks = 0  # ticks where a NaN/inf was kept out of the loop
        self.stale_ticks = 0  # ticks held level because the newest sample was too old

    def take_over(self, gamma_rad: float) -> None:
        """Engaging a vehicle found flying at ``gamma_rad``: the reference starts there (the
        prefilter at rest on it), so the first commands hold the vehicle where it is instead of
        pushing it to level (a bumpless take-over)."""
        if math.isfinite(gamma_rad):
            self.prefilter.state[:] = (gamma_rad, 0.0)
            self.last_raw_rad = gamma_rad

    def forget_latest(self) -> None:
        """The newest sample no longer compares with the next (a new time base: the first sample
        stamped by TIMESYNC, a restarted or another vehicle): the next one is the newest."""
        self.latest = None

    def ingest(self, tm: Telemetry) -> bool:
        """Keep the newest sample by vehicle timestamp; older, duplicate or non-finite ones
        are ignored (one NaN kept as 'latest' would poison every later prediction)."""
        if not all(math.isfinite(v) for v in (tm.t_meas_s, tm.t_arrival_s, tm.theta_rad, tm.n_y_g)):
            return False
        if self.latest is not None and tm.t_meas_s <= self.latest.t_meas_s:
            return False
        self.latest = tm
        return True

    def tick(self, now_s: float, raw_rad: float | None = None, measured: "LinkEstimate | None" = None,
             hold: bool = False, u_pilot_g: float | None = None) -> StationTick:
        """One control step at station time ``now_s``. ``raw_rad``: the pilot's command, or
        the configured profile when None. ``measured``: the link as measured (used when the
        predictor horizon is "measured"). ``hold``: the ground-side failsafe — command level
        1 g flight (u = 0) while still running the predictor and the reference.

        No NaN or inf enters the prefilter, the command history or lambda_hat: a non-finite
        pilot command keeps the last finite one, a non-finite measured link falls back to
        the configured delays, and a non-finite prediction or control output commands u = 0
        for this tick (``non_finite`` set, ``non_finite_ticks`` counted). ``u_pilot_g``: with
        controller ``direct``, a pilot model's own n_yc - 1 replaces the proportional stand-in."""
        raw = profile_command(self.profile, now_s) if raw_rad is None else raw_rad
        bad = not math.isfinite(raw)
        raw = self.last_raw_rad if bad else raw
        self.last_raw_rad = raw
        pf = self.prefilter
        theta_ref, theta_ref_dot = pf.x_c, pf.x_c_dot
        use_measured = self.measured_horizon and self.trusts(measured)
        uplink = (measured.uplink_s if use_measured else self.uplink_s) + self.vehicle_delay_s
        if self.ref_cfg.preview == "hold":
            theta_c, theta_c_dot = pf.preview(raw, uplink)
        else:
            theta_c, theta_c_dot = theta_ref, theta_ref_dot
        theta_m, ny_m, age = self._telemetry(now_s, use_measured)
        sample_age = now_s - self.latest.t_meas_s if self.latest is not None else math.inf
        stale = self.max_sample_age_s is not None and not sample_age <= self.max_sample_age_s
        stale = stale or (use_measured and not age + uplink <= self.max_horizon_s)
        hold = hold or stale
        pred = self.predictor.predict(theta_m, ny_m, age, now_s, self.history, uplink)
        s, lam = float("nan"), float("nan")
        pred_ok = math.isfinite(pred.theta_rad) and math.isfinite(pred.n_y_g)
        bad = bad or not pred_ok
        ref = (theta_c, theta_c_dot, pf.accel(raw, theta_c, theta_c_dot))
        if hold or not pred_ok:  # failsafe or a broken prediction: level 1 g, controller state kept
            u = 0.0
            lam = self.spasm.lambda_hat if self.spasm is not None else lam
        else:
            if isinstance(self.predictor, ImplicitPredictor):
                pred = self._implicit(theta_m, ny_m, ref)
            u, s, lam = self.command(pred, *ref, u_pilot_g=u_pilot_g)
        self.aims.record(now_s + uplink, theta_c)
        if not math.isfinite(u):  # min(max(nan, lo), hi) is nan: it must not reach the history
            bad, u = True, 0.0
        u_lim = min(max(u, self.ctrl_cfg.n_yc_min_g), self.ctrl_cfg.n_yc_max_g)
        self.history.record(now_s, u_lim)
        pf.step(raw)
        self.non_finite_ticks += bad
        self.stale_ticks += stale
        theta_p, ny_p = (pred.theta_rad, pred.n_y_g) if pred_ok else (theta_m, ny_m)
        return StationTick(now_s, theta_ref, theta_c, theta_c_dot, raw, theta_m, ny_m, age, theta_p,
                           ny_p, pred.horizon_s, s, lam, u, u_lim, bad, sample_age, stale)

    def trusts(self, measured: "LinkEstimate | None") -> bool:
        """A measured link the horizon may follow: measured, consistent, finite, within the bound."""
        return (measured is not None and measured.valid and not measured.suspect
                and math.isfinite(measured.uplink_s) and math.isfinite(measured.downlink_s)
                and measured.uplink_s + measured.downlink_s + self.vehicle_delay_s <= self.max_horizon_s)

    def _telemetry(self, now_s: float, use_measured: bool) -> tuple[float, float, float]:
        """(theta, incremental n_y, age) of the latest sample; before any: level flight, one downlink old."""
        tm = self.latest
        if tm is None:
            return 0.0, 0.0, self.downlink_s
        if use_measured:  # the sample's own timestamp on the station clock
            age = max(now_s - tm.t_meas_s, 0.0)
        else:  # known-delay mode (the paper's): configured downlink + time since arrival
            age = self.downlink_s + (now_s - tm.t_arrival_s)
        return tm.theta_rad, tm.n_y_g - 1.0, age if math.isfinite(age) else self.downlink_s

    def _measured_error(self) -> float | None:
        """The newest sample's angle error against what the station aimed at for its instant."""
        aim = self.aims.at(self.latest.t_meas_s) if self.latest is not None else None
        return None if aim is None else self.latest.theta_rad - aim

    def command(self, pred: Prediction, theta_c: float, theta_c_dot: float, theta_c_ddot: float,
                u_pilot_g: float | None = None) -> tuple[float, float, float]:
        """(u unlimited, s, lambda_hat) of the configured controller at a prediction; advances its state."""
        nan, kind = float("nan"), self.ctrl_cfg.kind
        if kind == "spasm":
            e_measured = self._measured_error() if self.spasm.p.k_i > 0 else None  # only its integral reads it
            out = self.spasm.update(pred.theta_rad, pred.n_y_g, theta_c, theta_c_dot, self.dt_s, theta_c_ddot,
                                    e_measured)
            return out.u_g, out.s, out.lambda_hat
        if kind == "lqr":
            return self.lqr.update(pred.theta_rad, pred.n_y_g, theta_c, theta_c_dot, self.dt_s).u_g, nan, nan
        if kind == "dsmc":
            out = self.dsmc.update(pred.theta_rad, pred.n_y_g, theta_c, theta_c_dot, self.dt_s, theta_c_ddot)
            return out.u_g, out.s, nan
        if u_pilot_g is not None:  # direct, flown by a pilot model (rps_gcs.pilot.model)
            return u_pilot_g, nan, nan
        # direct: a pilot model (gain on the displayed error) flies n_yc, no station loop
        return direct_step(self.direct, pred.theta_rad, theta_c, theta_c_dot), nan, nan

    def _implicit(self, theta_m: float, ny_m: float, ref: tuple[float, float, float]) -> Prediction:
        """Eq. (12) read implicitly: the prediction at the (limited) command the controller
        computes from that very prediction. Each trial runs on copies of the controllers."""
        saved = (self.spasm, self.lqr, self.dsmc)

        def command_of(u: float) -> float:
            self.spasm, self.lqr, self.dsmc = (copy.copy(c) for c in saved)
            return self.command(self.predictor.at(theta_m, ny_m, u), *ref)[0]

        try:
            u = solve_fixed_point(command_of, self.ctrl_cfg.n_yc_min_g, self.ctrl_cfg.n_yc_max_g)
        finally:
            self.spasm, self.lqr, self.dsmc = saved
        return self.predictor.at(theta_m, ny_m, u)
