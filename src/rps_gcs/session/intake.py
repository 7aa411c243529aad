"""Everything the vehicle sends, turned into the station's view of it: MAVLink events from the
endpoint, the two halves of each sample paired, the vehicle clock moved onto the station's by
TIMESYNC, a vehicle restart recognised, the autopilot's heartbeats and parameters passed to the
hand-over. No I/O of its own: the bytes come from a transport, notices go to the ``event``
callback, and what it took (``Taken``) is returned for the process to record and show.

It never works through a backlog as if it were fresh: a wake-up hands over everything the
socket held (``receive_batch``), each datagram with how long it waited in the kernel, so every
arrival is timed when it came, not when it was read. Every message is taken (TIMESYNC, modes,
parameters), every sample counts toward the link's rate and delays, but a sample that waited in
the kernel longer than ``BACKLOG_WAIT_S`` behind a newer one (a backlog) is neither flown nor
recorded, only counted (``backlog_dropped``): the newest of the batch is."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from rps_gcs.mavlink.endpoint import (Assembler, GcsEndpoint, Kinematics, Load, ParamValue, Retargeted, StatusText,
                                      Synced, VehicleHeartbeat)
from rps_gcs.config.gcs import sample_age_bound_s
from rps_gcs.mavlink.modes import mode_name
from rps_gcs.mavlink.vehicle import VehicleState, observe
from rps_gcs.session.handover import Handover
from rps_gcs.session.health import LATE_BOUND_S
from rps_gcs.session.link import LinkMonitor, StreamWatch
from rps_gcs.station import Station, Telemetry

# a datagram that waited in the kernel longer than this was read behind: the station's
# overload bound (rps_gcs.session.health.LATE_BOUND_S)
BACKLOG_WAIT_S = LATE_BOUND_S
RESTART_JUMP_S = 1.0  # the vehicle clock going back by more than this: the vehicle rebooted
REFUSED = (("rx_non_finite", "non-finite telemetry values dropped"),
           ("rx_future_stamped", "telemetry stamped in the future (by TIMESYNC) refused"))


EventFn = Callable[..., None]  # (text, level="INFO", key=None)


@dataclass(frozen=True)
class PairedSample:
    """Both halves of one vehicle sample, as they arrived (``waited_s`` in the kernel before
    the station read them)."""

    t_arrival_s: float
    t_vehicle_s: float
    gamma_rad: float
    n_y_g: float
    speed_mps: float
    waited_s: float = 0.0


@dataclass(frozen=True)
class Taken:
    """A sample the station took as its newest: what the flight record and the display keep."""

    t_arrival_s: float
    t_meas_s: float  # its vehicle stamp on the station's clock
    gamma_rad: float
    n_y_g: float  # as measured (the station flies its vertical-plane part)


@dataclass
class IntakeCounts:
    """The samples received but not flown, by reason (the summary's)."""

    stale_samples: int = 0  # not newer than the station's newest: a duplicate or reordered
    samples_over_age: int = 0  # older than the age bound when read: taken, but the tick holds
    backlog_dropped: int = 0  # read in one wake-up behind a newer one


class Intake:
    def __init__(self, cfg, ep: GcsEndpoint, station: Station, link: LinkMonitor, handover: Handover,
                 event: EventFn):
        self.cfg, self.ep, self.station, self.link = cfg, ep, station, link
        self.handover, self.event = handover, event
        self.counts = IntakeCounts()
        self.asm = Assembler()
        self.last_vehicle_t: float | None = None
        self.speed_mps = cfg.predictor.V_mps  # the newest sample's speed (the model's until one came)
        self.telemetry_requested = False
        self._reported: dict[str, int] = {}  # refused-input counts already announced
        self.age_bound_s = sample_age_bound_s(cfg)
        self._future_seen = 0
        self._others_said: tuple[int, ...] = ()
        self.latest_synced = False  # the newest sample's age comes from the TIMESYNC offset
        self.vehicle = VehicleState()  # what the followed vehicle last said about itself
        self._retargeted: Retargeted | None = None  # the endpoint followed another vehicle this batch
        self.stream_watch = StreamWatch(cfg.station.telemetry_rate_hz)

    def receive_batch(self, now_s: float, batch, stream: bool, transport) -> list[Taken]:
        """What one wake-up read: ``batch`` of (bytes, address, seconds it waited in the kernel);
        returns the samples taken. The frames' bytes stay with the endpoint (``take_received``)."""
        pending: list[PairedSample] = []  # the samples paired in this batch
        for data, addr, late_s in batch:
            t_arr = now_s - late_s
            events = self.ep.receive(t_arr, data, stream=stream)
            if self.ep.from_target:
                transport.heard_target(t_arr, addr)  # only the vehicle we follow may become the peer
            for ev in events:
                if isinstance(ev, (Kinematics, Load)):
                    pair = self._half_sample(ev)
                    if pair is not None:
                        pending.append(PairedSample(t_arr, *pair, late_s))
                else:
                    self.handle(t_arr, ev)
        taken = self._samples(now_s, pending)
        self._report_refused(now_s)
        self._systems(now_s)
        return taken

    def _systems(self, now_s: float) -> None:
        """A provisional target replaced, and other autopilots on the link, said (once per set)."""
        if self._retargeted is not None:
            was, now = self._retargeted.was, self._retargeted.now
            self._retargeted = None
            self.event(f"vehicle sysid {was} streamed no telemetry: now following sysid {now}, "
                       "which does (station.target_system fixes the choice)", "WARN")
            self._restart_session()
            self.handover.new_vehicle()
            self.ep.sample_sources(None, None)
            self.telemetry_requested = False
        others = tuple(self.ep.others_heard(now_s))
        if others and others != self._others_said:
            which = "the vehicle" if self.ep.target_locked else "provisionally (it streams nothing yet)"
            self.event(f"another autopilot on the link: sysid {', '.join(map(str, others))} besides sysid "
                       f"{self.ep.target_system}, followed {which}; its frames are ignored: set "
                       "station.target_system to fix the choice, sign the link to shut strangers out",
                       "WARN", key="others")
        self._others_said = others

    def _samples(self, now_s: float, pending: list[PairedSample]) -> list[Taken]:
        """Every sample of a batch times the link; of a backlog only the newest is flown."""
        if not pending:
            return []
        newest = max(pending, key=lambda p: p.t_vehicle_s)
        taken = []
        for p in pending:
            if p is newest or p.waited_s <= BACKLOG_WAIT_S:
                t = self.sample(p.t_arrival_s, p.t_vehicle_s, p.gamma_rad, p.n_y_g, p.speed_mps, read_s=now_s)
                taken += [t] if t is not None else []
            else:
                if self.link.arrived(p.t_arrival_s):
                    self.event("telemetry regained: normal control resumes")
                self.link.stamp(self.ep.sync, p.t_arrival_s, p.t_vehicle_s)
                self.counts.backlog_dropped += 1
        return taken

    def handle(self, now_s: float, ev) -> list[Taken]:
        """One event of the endpoint's at ``now_s``; returns the sample it completed, if taken."""
        self.vehicle = observe(self.vehicle, ev)
        if isinstance(ev, (Kinematics, Load)):
            pair = self._half_sample(ev)
            return self._samples(now_s, [PairedSample(now_s, *pair)]) if pair is not None else []
        if isinstance(ev, Synced):
            self.link.synced(self.ep.sync, now_s)
        elif isinstance(ev, StatusText):
            self.event(f"vehicle: {ev.text}", "WARN" if ev.severity <= 4 else "INFO")
        elif isinstance(ev, VehicleHeartbeat):
            self._heartbeat(now_s, ev)
        elif isinstance(ev, ParamValue):
            self.handover.param(ev)
        elif isinstance(ev, Retargeted):
            self._retargeted = ev  # said, and the session restarted, once the batch is read
        return []

    def _half_sample(self, ev) -> tuple[float, float, float, float] | None:
        if self.last_vehicle_t is not None and ev.t_vehicle_s < self.last_vehicle_t - RESTART_JUMP_S:
            self.event(f"vehicle clock went back {self.last_vehicle_t:.1f} s -> {ev.t_vehicle_s:.1f} s: "
                       "vehicle restarted", "WARN")
            self._restart_session()
        self.last_vehicle_t = max(self.last_vehicle_t or ev.t_vehicle_s, ev.t_vehicle_s)
        return self.asm.add(ev)

    def sample(self, now_s: float, t_vehicle_s: float, gamma_rad: float, n_y_g: float, speed_mps: float,
               read_s: float | None = None) -> Taken | None:
        """One sample that arrived at ``now_s`` (read at ``read_s``, later when it waited): what
        the station took, or None for one not newer than its newest."""
        synced = self.ep.sync.best(now_s) is not None  # stamped on the vehicle's clock, or one downlink back
        if synced and not self.latest_synced:
            self.station.forget_latest()  # two time bases do not compare: the first synced sample is the newest
        t_meas = self.link.stamp(self.ep.sync, now_s, t_vehicle_s)
        if self.link.arrived(now_s):  # the link is alive whatever order samples come in
            self.event("telemetry regained: normal control resumes")
        if (read_s if read_s is not None else now_s) - t_meas > self.age_bound_s:
            self.counts.samples_over_age += 1  # ingested (it is the newest) but never flown: the tick holds
        # the longitudinal model's load is the body load's vertical-plane part, V gamma_dot =
        # g (n cos(phi) - cos(gamma)): in a banked turn (an autopilot's loiter before engaging)
        # n_z ~ 1/cos(phi) is not a climb
        roll = self.vehicle.roll_rad if math.isfinite(self.vehicle.roll_rad) else 0.0
        if not self.station.ingest(Telemetry(t_meas, now_s, gamma_rad, n_y_g * math.cos(roll))):
            self.counts.stale_samples += 1
            return None  # duplicate or older than what we have: recognised by its timestamp
        self.speed_mps = speed_mps
        self.latest_synced = synced
        return Taken(now_s, t_meas, gamma_rad, n_y_g)

    def _heartbeat(self, now_s: float, ev: VehicleHeartbeat) -> None:
        self.handover.heartbeat(ev)
        ad = self.handover.adapter
        if self.ep.kinematics_source is None:
            self.ep.sample_sources(ad.kinematics_msg, ad.load_msg)
        # pair the halves of one sample within the adapter's tolerance, or half a telemetry
        # period when that is wider (an autopilot whose streams are out of phase still pairs)
        rate_hz = self.cfg.station.telemetry_rate_hz
        tol = max(ad.pairing_tol_s, 0.5 / rate_hz)
        if self.asm.paired == 0 and self.asm.tol_s != tol:
            self.asm = Assembler(tol)
        if not self.telemetry_requested:  # the first heartbeat of *our* vehicle (others do not count)
            self.telemetry_requested = True
            self.event(f"vehicle sysid {ev.sysid} (autopilot {ev.autopilot}, "
                       f"mode {mode_name(ev.autopilot, ev.custom_mode)}) "
                       f"heard; adapter {ad.name}; requesting telemetry")
            self.ep.request_intervals(rate_hz, ad.wanted, now_s)
            self.handover.request_params(now_s)  # at once: the limits are a round trip away

    def watch_streams(self, now_s: float) -> bool:
        """Samples that stopped are asked for again within a few telemetry periods (StreamWatch);
        True when a request is queued on the endpoint."""
        ad = self.handover.adapter
        if self.ep.target_system is None or ad is None or not self.telemetry_requested:
            return False
        est, last = self.link.estimate, self.link.last_arrival_s
        rtt = est.rtt_s if est.valid else est.uplink_s + est.downlink_s  # the configured delays until measured
        if not self.stream_watch.due(now_s, last, rtt, self.link.typical_interval_s):
            return False
        self.ep.request_intervals(self.cfg.station.telemetry_rate_hz, ad.wanted, now_s)
        self.event(f"telemetry stopped {now_s - last:.2f} s ago: asked the vehicle for its streams again "
                   f"(a lost request, a rebooted vehicle, or another sender's SET_MESSAGE_INTERVAL: "
                   f"unsigned MAVLink lets anyone change them)", "WARN", key="stream_rerequests")
        return True

    def _restart_session(self) -> None:
        """Everything measured against the vehicle's clock is gone (a restart, another vehicle)."""
        self.station.forget_latest()
        self.latest_synced = False
        self.ep.restart_clock()
        self.asm = Assembler(self.asm.tol_s)
        self.last_vehicle_t = None
        self.link.reset()

    def _report_refused(self, now_s: float) -> None:
        """One (coalesced) event for telemetry the endpoint refused: non-finite or stamped in
        the future (which also tells the link estimate). The counts are in the summary's counters."""
        c = self.ep.counters
        for _ in range(min(c.rx_future_stamped - self._future_seen, 8)):
            self.link.future_stamped(now_s)
        self._future_seen = c.rx_future_stamped
        n = self.counts.backlog_dropped
        if n and n != self._reported.get("backlog_dropped"):
            self._reported["backlog_dropped"] = n
            self.event(f"backlog: samples read more than {BACKLOG_WAIT_S * 1e3:.0f} ms after they came "
                       f"were not flown (the newest of each read is): {n} so far", "WARN", key="backlog")
        for name, what in REFUSED:
            n = getattr(c, name)
            if n and n != self._reported.get(name):
                self._reported[name] = n
                self.event(f"{what}: {n} so far", "WARN", key=name)
