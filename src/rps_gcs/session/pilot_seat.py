"""Who flies the station: the configured profile, a MANUAL_CONTROL stick, or the crossover pilot
model looking at the HUD (pure: the stick's bytes come from the process, the display from the
last tick)."""

from __future__ import annotations

from rps_gcs.pilot.manual import ManualControlInput
from rps_gcs.pilot.model import ModelPilot, equalisation
from rps_gcs.pilot.reference import Prefilter, raw_command
from rps_gcs.station import StationTick


def model_pilot(cfg) -> ModelPilot | None:
    """The crossover pilot of ``pilot.model`` (None unless ``pilot.source = "model"``): it flies
    n_yc with controller ``direct``, the gamma command through any station loop otherwise.
    ``cfg``: the station file (rps-gcs's or the lockstep simulation's)."""
    if cfg.pilot.source != "model":
        return None
    flies = "n_yc" if cfg.controller.kind == "direct" else "gamma"
    eq = equalisation(cfg.pilot.model, flies, cfg.predictor.V_mps, cfg.predictor.T_bar_s,
                      cfg.reference.prefilter.omega_n_radps)
    dt = 1.0 / cfg.station.control_rate_hz
    return ModelPilot(cfg.pilot.model, eq, Prefilter(cfg.reference.prefilter, dt), dt)


class PilotSeat:
    def __init__(self, cfg):
        self.cfg = cfg
        self.manual = ManualControlInput(cfg.pilot.stick_full_scale_rad)
        self.model = model_pilot(cfg)
        self.found_rad = 0.0  # the flight-path angle found at engagement (``take_over``)
        self.found_at_s: float | None = None  # when (station time): engagement, or the adapter taking pitch

    def take_over(self, gamma_rad: float, t_s: float | None = None) -> None:
        """Engaging a vehicle found at ``gamma_rad``: until the profile starts (and for a "hold"
        profile, or before the first stick input) the command is to hold it, not level."""
        self.found_rad, self.found_at_s = gamma_rad, t_s

    def command(self, tau_s: float) -> float:
        """The gamma command of the profile or the stick ``tau_s`` after engaging."""
        if self.cfg.pilot.source == "manual_control":
            t = self.manual.theta_c_rad
            return self.found_rad if t is None else t  # no stick yet: hold what was found
        p = self.cfg.reference.profile
        if p.kind == "hold" or tau_s < p.start_s:
            return self.found_rad
        return raw_command(p, min(tau_s, self.cfg.station.profile_duration_s))

    def inputs(self, tau_s: float, shown: StationTick | None) -> tuple[float, float | None]:
        """(the gamma command, the pilot's own n_yc - 1 or None). The pilot model flies the
        profile as its task looking at ``shown`` (the last tick, as the HUD drew it): with
        controller ``direct`` it flies n_yc (the profile stays the reference), otherwise it
        commands gamma."""
        raw = self.command(tau_s)
        if self.model is None:
            return raw, None
        out = self.model.step(raw, shown.theta_delayed_rad if shown else 0.0, shown.theta_pred_rad if shown else 0.0)
        return (raw, out) if self.cfg.controller.kind == "direct" else (out, None)
