"""The autopilot the station flies: its adapter (chosen from the first HEARTBEAT when
``adapter.kind = "auto"``), its limits read as parameters before engaging, the mode requests
and the hand-back, the stall-protection notices. I/O-free: frames go into the sans-I/O
``GcsEndpoint``'s queue and notices to the ``event`` callback; the process sends and logs."""

from __future__ import annotations

import math
from typing import Callable

from rps_gcs.adapters import VehicleView, kind_for_autopilot, make_adapter
from rps_gcs.adapters.envelope import Envelope
from rps_gcs.mavlink.endpoint import GcsEndpoint, ParamValue, VehicleHeartbeat
from rps_gcs.mavlink.modes import mode_name
from rps_gcs.session.engagement import MODE_REQUESTS_MAX, Engagement, ParamReader

EventFn = Callable[..., None]  # (text, level="INFO", key=None)


class Handover:
    def __init__(self, adapter_cfg, ep: GcsEndpoint, event: EventFn):
        self.cfg = adapter_cfg
        self.ep = ep
        self.event = event
        self.adapter = make_adapter(adapter_cfg.kind, adapter_cfg) if adapter_cfg.kind != "auto" else None
        self.engagement = Engagement(adapter_cfg.engage)
        self.params = ParamReader()
        self.vehicle_mode: int | None = None
        self.protecting = False  # the adapter's stall protection is flying

    @property
    def envelope(self) -> Envelope | None:
        """The adapter when it reads the autopilot's limits (ardupilot, px4), else None."""
        return self.adapter if isinstance(self.adapter, Envelope) else None

    def missing_params(self) -> tuple[str, ...]:
        env = self.envelope
        return env.missing_params() if env is not None else ()

    def ready(self) -> bool:
        """An adapter, and (when taking the mode) every limit it needs read."""
        return self.adapter is not None and not (self.cfg.engage and self.missing_params())

    # ---- from the vehicle ---------------------------------------------------------------
    def new_vehicle(self) -> None:
        """Another vehicle is followed: its mode is not known yet, and with ``adapter.kind =
        "auto"`` its adapter is chosen again from its HEARTBEAT."""
        if self.cfg.kind == "auto":
            self.adapter = None
        self.vehicle_mode = None

    def heartbeat(self, ev: VehicleHeartbeat) -> None:
        if ev.custom_mode != self.vehicle_mode:
            if self.vehicle_mode is not None:
                # a change is news, not a fault: the engagement says when one is unwanted
                self.event(f"vehicle mode {mode_name(ev.autopilot, self.vehicle_mode)} -> "
                           f"{mode_name(ev.autopilot, ev.custom_mode)} (custom_mode {ev.custom_mode})")
            self.vehicle_mode = ev.custom_mode
        if self.adapter is None:
            kind = kind_for_autopilot(ev.autopilot)
            if kind is None:
                kind = "rps"
                self.event(f"autopilot type {ev.autopilot} unknown to rps: using the rps adapter "
                           "(set adapter.kind to choose)", "WARN")
            self.adapter = make_adapter(kind, self.cfg)
        notice = self.engagement.heartbeat(ev.custom_mode, self.adapter.is_engaged_mode(ev.custom_mode))
        if notice is not None:
            self.event(*notice)

    def param(self, ev: ParamValue) -> None:
        env = self.envelope
        if env is None or not env.apply_param(ev.name, ev.value):
            return
        if self.params.received(ev.name, ev.value) and not env.missing_params() and not self.params.announced:
            self.params.announced = True
            lim, guard = env.limits, env.stall_guard_mps
            self.event(f"autopilot limits read: pitch [{math.degrees(lim.min_rad):.1f}, "
                       f"{math.degrees(lim.max_rad):.1f}] deg"
                       + (f", stall protection below {guard:.1f} m/s" if guard else ""))

    # ---- to the vehicle -----------------------------------------------------------------
    def request_params(self, now_s: float) -> None:
        """Ask for the adapter's parameters until they are all in (bounded)."""
        env = self.envelope
        if not self.cfg.engage or env is None or self.ep.target_system is None:
            return
        failed_before = self.params.failed
        names = self.params.names_to_request(env.params_wanted, env.missing_params())
        if self.params.failed and not failed_before:
            self.event(f"autopilot never reported {', '.join(env.missing_params())}: not engaging "
                       "(the limits are read, not assumed)", "ERROR")
        if names is not None:
            self.ep.request_params(names, now_s)

    def request_mode(self, now_s: float, view: VehicleView) -> None:
        e = self.engagement
        if not e.mode_request_due(now_s, self.adapter.mode_delay_s):
            return
        frames = self.adapter.engage_frames(view)
        if not frames:
            e.no_mode_needed()
            return
        n = e.requested(now_s)
        for m in frames:
            self.ep.send(now_s, m)
        self.event(f"engage: requesting the {self.adapter.name} control mode (try {n})")
        if n == MODE_REQUESTS_MAX:
            self.event("engage: last mode request; if the autopilot refuses, it keeps its own mode", "WARN")

    def hand_back(self, now_s: float, view: VehicleView) -> None:
        """On exit (and on an internal error): the previous mode back, once, only if we changed it."""
        if self.adapter is None or self.ep.target_system is None or not self.engagement.hand_back_due():
            return
        frames = self.adapter.disengage_frames(view, self.engagement.mode_before)
        for _ in range(2):  # the link may lose one
            for m in frames:
                self.ep.send(now_s, m)
        if frames:
            self.event(f"disengage: handing back custom_mode {self.engagement.mode_before}")
        else:
            self.event("disengage: no mode to hand back; the autopilot's command timeout takes over")

    def stall_notice(self, airspeed_mps: float | None) -> None:
        """Say when the adapter's stall protection takes over and when it lets go (at the
        vehicle's last measured ``airspeed_mps``)."""
        env = self.envelope
        now_protecting = env is not None and env.protecting
        if now_protecting == self.protecting:
            return
        self.protecting = now_protecting
        if now_protecting:
            self.event(f"STALL PROTECTION: airspeed {airspeed_mps:.1f} m/s below "
                       f"{env.stall_guard_mps:.1f} m/s: wings level, nose down, full thrust", "ERROR")
        else:
            self.event(f"stall protection ended: airspeed {airspeed_mps:.1f} m/s; the station flies again",
                       "WARN")
