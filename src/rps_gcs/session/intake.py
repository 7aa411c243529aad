"""Everything the vehicle sends, turned into the station's view of it: MAVLink events from the
endpoint, the two halves of each sample paired, the vehicle clock moved onto the station's by
TIMESYNC, a vehicle restart recognised, the autopilot's heartbeats and parameters passed to the
hand-over. No I/O of its own: the bytes come from a transport, notices go to the outputs."""

from __future__ import annotations

import math

from rps_gcs.mavlink.endpoint import (Assembler, GcsEndpoint, Kinematics, Load, ParamValue, StatusText, Synced,
                                      VehicleHeartbeat)
from rps_gcs.mavlink.modes import mode_name
from rps_gcs.session.handover import Handover
from rps_gcs.session.link import LinkMonitor
from rps_gcs.session.record import FlightRecord
from rps_gcs.station import Station, Telemetry

RESTART_JUMP_S = 1.0  # the vehicle clock going back by more than this: the vehicle rebooted
REFUSED = (("rx_non_finite", "non-finite telemetry values dropped"),
           ("rx_future_stamped", "telemetry stamped in the future (by TIMESYNC) refused"))


class Intake:
    def __init__(self, cfg, ep: GcsEndpoint, station: Station, link: LinkMonitor, handover: Handover,
                 record: FlightRecord, outputs):
        self.cfg, self.ep, self.station, self.link = cfg, ep, station, link
        self.handover, self.record, self.outputs = handover, record, outputs
        self.asm = Assembler()
        self.last_vehicle_t: float | None = None
        self.speed_mps = cfg.predictor.V_mps  # the newest sample's speed (the model's until one came)
        self.telemetry_requested = False
        self.engaged_at_s = lambda: handover.engagement.engaged_at_s
        self._reported: dict[str, int] = {}  # refused-input counts already announced

    def receive(self, now_s: float, data: bytes, addr, stream: bool, transport) -> None:
        events = self.ep.receive(now_s, data, stream=stream)
        if self.ep.from_target:
            transport.heard_target(now_s, addr)  # only the vehicle we follow may become the peer
        if self.ep.rx_raw:
            raw, self.ep.rx_raw = self.ep.rx_raw, []
            self.outputs.frames(raw)
        for ev in events:
            self.handle(now_s, ev)
        self._report_refused()

    def handle(self, now_s: float, ev) -> None:
        if isinstance(ev, (Kinematics, Load)):
            self._half_sample(now_s, ev)
        elif isinstance(ev, Synced):
            self.link.synced(self.ep.sync, now_s)
        elif isinstance(ev, StatusText):
            self.outputs.event(f"vehicle: {ev.text}", "WARN" if ev.severity <= 4 else "INFO")
        elif isinstance(ev, VehicleHeartbeat):
            self._heartbeat(now_s, ev)
        elif isinstance(ev, ParamValue):
            self.handover.param(ev)

    def _half_sample(self, now_s: float, ev) -> None:
        if self.last_vehicle_t is not None and ev.t_vehicle_s < self.last_vehicle_t - RESTART_JUMP_S:
            self.outputs.event(f"vehicle clock went back {self.last_vehicle_t:.1f} s -> {ev.t_vehicle_s:.1f} s: "
                               "vehicle restarted", "WARN")
            self.station.latest = None
            self.ep.sync = type(self.ep.sync)()
            self.asm = Assembler(self.asm.tol_s)
            self.last_vehicle_t = None
            self.link.reset()
        self.last_vehicle_t = max(self.last_vehicle_t or ev.t_vehicle_s, ev.t_vehicle_s)
        pair = self.asm.add(ev)
        if pair is not None:
            self.sample(now_s, *pair)

    def sample(self, now_s: float, t_vehicle_s: float, gamma_rad: float, n_y_g: float, speed_mps: float) -> None:
        t_meas = self.link.stamp(self.ep.sync, now_s, t_vehicle_s)
        if self.link.arrived(now_s):  # the link is alive whatever order samples come in
            self.outputs.event("telemetry regained: normal control resumes")
        # the longitudinal model's load is the body load's vertical-plane part, V gamma_dot =
        # g (n cos(phi) - cos(gamma)): in a banked turn (an autopilot's loiter before engaging)
        # n_z ~ 1/cos(phi) is not a climb
        roll = self.ep.roll_rad if self.ep.roll_rad is not None and math.isfinite(self.ep.roll_rad) else 0.0
        if not self.station.ingest(Telemetry(t_meas, now_s, gamma_rad, n_y_g * math.cos(roll))):
            self.record.stale_samples += 1
            return  # duplicate or older than what we have: recognised by its timestamp
        self.speed_mps = speed_mps
        engaged = self.engaged_at_s()
        self.record.sample(None if engaged is None else now_s - engaged, t_meas, gamma_rad, n_y_g)
        self.outputs.scalars(now_s, {"fpa/delayed": math.degrees(gamma_rad), "ny/delayed": n_y_g - 1.0})

    def _heartbeat(self, now_s: float, ev: VehicleHeartbeat) -> None:
        self.handover.heartbeat(ev)
        ad = self.handover.adapter
        if self.ep.kinematics_source is None:
            self.ep.kinematics_source, self.ep.load_source = ad.kinematics_msg, ad.load_msg
        # pair the halves of one sample within the adapter's tolerance, or half a telemetry
        # period when that is wider (an autopilot whose streams are out of phase still pairs)
        rate_hz = self.cfg.station.telemetry_rate_hz
        tol = max(ad.pairing_tol_s, 0.5 / rate_hz)
        if self.asm.paired == 0 and self.asm.tol_s != tol:
            self.asm = Assembler(tol)
        if not self.telemetry_requested:  # the first heartbeat of *our* vehicle (others do not count)
            self.telemetry_requested = True
            self.outputs.event(f"vehicle sysid {ev.sysid} (autopilot {ev.autopilot}, mode {mode_name(ev.autopilot, ev.custom_mode)}) "
                               f"heard; adapter {ad.name}; requesting telemetry")
            self.ep.request_intervals(rate_hz, ad.wanted, now_s)

    def _report_refused(self) -> None:
        """One (coalesced) event for telemetry the endpoint refused: non-finite or stamped in
        the future. The counts are in the summary's counters."""
        c = self.ep.counters
        for name, what in REFUSED:
            n = getattr(c, name)
            if n and n != self._reported.get(name):
                self._reported[name] = n
                self.outputs.event(f"{what}: {n} so far", "WARN", key=name)
