"""rps-gcs: the ground-station process. A thin asyncio shell around the pure cores.

The shell owns the clock, the socket, the files and the display; the decisions are made by
``GcsEndpoint`` (MAVLink), ``Station`` (prediction and control), ``Assembler`` (telemetry) and
the autopilot adapter (rps_gcs.adapters: what n_yc looks like on the wire, and the mode
change). Transports: udpin, udpout, tcp (connect), tcpin (listen), a serial device.

A real autopilot (adapter ``ardupilot`` or ``px4``) is never commanded 1 g by the station when
telemetry stops: the station stops streaming so the autopilot's own timeout and failsafe act.
Only the ``rps`` adapter keeps today's ground-side 1 g hold.
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import signal
import socket
import time
from collections import deque
from dataclasses import asdict
from pathlib import Path

import numpy as np

from rps_gcs.adapters import VehicleView, kind_for_autopilot, make_adapter
from rps_gcs.adapters.envelope import Envelope
from rps_gcs.config.gcs import GcsFile
from rps_gcs.connection import Endpoint
from rps_gcs.display.rerun_display import DEG, Display
from rps_gcs.events import EventLog
from rps_gcs.mavlink.endpoint import (Assembler, CommandAck, GcsEndpoint, Kinematics, Load, ParamValue, StatusText,
                                      Synced, VehicleHeartbeat)
from rps_gcs.mavlink import signing
from rps_gcs.metrics import Ring, tracking_metrics
from rps_gcs.pilot.manual import ManualControlInput
from rps_gcs.pilot.reference import raw_command
from rps_gcs.station import LinkEstimate, Station, Telemetry

RESTART_JUMP_S = 1.0
UDP_RCVBUF_BYTES = 4 << 20  # the kernel caps it at net.core.rmem_max
MODE_REQUEST_PERIOD_S = 1.0
MODE_REQUESTS_MAX = 5
PARAM_REQUESTS_MAX = 10  # one a second: the autopilot's limits must be read before engaging
TCP_RETRY_S = 0.5
# udpin: another address is adopted only after the current peer has been silent this long (on
# an unsigned link a spoofed HEARTBEAT of our vehicle's sysid is a valid frame; signing closes it)
PEER_HOLD_S = 1.0
TCP_WRITE_BUFFER_LIMIT = 1 << 20  # a stream peer that stops reading: frames are dropped, not queued


SUMMARY_RESERVE_BYTES = 512 << 10


def reserve_space(path: Path, size_bytes: int = SUMMARY_RESERVE_BYTES) -> bool:
    """Allocate ``size_bytes`` for ``path`` now, so that writing it at the end of a flight
    does not need free space (the disk may be full by then). False when that is not possible."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o644)
        try:
            os.posix_fallocate(fd, 0, size_bytes)
        finally:
            os.close(fd)
        return True
    except (OSError, AttributeError):  # no room now, or no fallocate on this platform
        try:
            path.unlink()
        except OSError:
            pass
        return False


def write_json_atomic(path: Path, obj) -> None:
    """Write ``obj`` as JSON to a temporary file beside ``path`` (into the space
    ``reserve_space`` set aside for it, if it did), then rename it over ``path``: a reader
    never sees a half-written file, and a full disk costs no summary that fits. Raises OSError."""
    tmp = path.with_name(path.name + ".tmp")
    data = (json.dumps(obj, indent=2) + "\n").encode()
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT, 0o644)  # no O_TRUNC: keep the reserved blocks
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.ftruncate(fd, len(data))
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def _pcts(values) -> dict | None:
    if not len(values):
        return None
    a = values.values() if isinstance(values, Ring) else np.asarray(values)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max()),
            "n": int(a.size)}  # the vehicle clock going back by more than this: the vehicle rebooted


class _Udp(asyncio.DatagramProtocol):
    def __init__(self, on_datagram):
        self.on_datagram = on_datagram

    def datagram_received(self, data, addr):
        self.on_datagram(data, addr)

    def error_received(self, exc):  # ICMP port unreachable while the vehicle is down: harmless
        pass


class GcsProcess:
    def __init__(self, cfg: GcsFile, endpoint: Endpoint, out_dir: Path, viewer: str | None = None,
                 clock=time.monotonic, pilot_endpoint: Endpoint | None = None, signing_key: bytes | None = None):
        self.cfg = cfg
        self.conn = endpoint
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.clock = clock
        st = cfg.station
        if signing_key is None and cfg.signing.key_file:
            signing_key = signing.load_key(cfg.signing.key_file)
        self.t0 = clock()
        self.ep = GcsEndpoint(st.sysid, st.compid, st.target_system or None, signing_key=signing_key,
                              unix_at_zero_s=time.time())
        ad = cfg.adapter
        self.adapter = make_adapter(ad.kind, ad) if ad.kind != "auto" else None
        self.mode_requests = 0
        self.next_mode_request_s = 0.0
        self.mode_confirmed = False
        self.mode_before: int | None = None
        self.mode_lost = False
        self.streaming = False
        self.param_requests = 0
        self.params_failed = False
        self.autopilot_params: dict[str, float] = {}
        self.protecting = False  # the adapter's stall protection is flying
        self.aborted = False  # an internal error while engaged: control handed back, no more commands
        self.command_override = None  # (tau_s, StationTick) -> n_yc: rps-ident flies its excitation
        self._limits_announced = False
        self._handed_back = False
        self.pitch_cmds: deque = deque(maxlen=int(3600 * st.control_rate_hz))
        self.station = Station(cfg.controller, cfg.predictor, cfg.reference, st.control_rate_hz,
                               cfg.link.uplink_delay_s, cfg.link.downlink_delay_s)
        self.asm = Assembler()
        from rps_gcs.tlog import TlogWriter

        self.tlog = TlogWriter(self.out / "gcs.tlog")
        d = cfg.display
        self.display = Display(self.out / "run.rrd", application_id="rps-gcs", viewer=viewer or d.viewer,
                               memory_limit=d.memory_limit, web_port=d.web_port, grpc_port=d.grpc_port, write_footer=False)
        self.peer: tuple[str, int] | None = None
        self.transport = None
        self.writer = None  # tcp / tcpin: the current stream
        self.serial = None
        self.engaged_at: float | None = None
        self.last_arrival: float | None = None
        self.last_vehicle_t: float | None = None
        self.failsafe = False
        self.events: list[dict] = []
        self.event_log = EventLog(self.events)  # coalesced and capped (issue 11)
        self.output_errors: dict[str, int] = {}  # file write failures by output
        self._reported: dict[str, int] = {}  # refused-input counts already announced
        self._peer_heard_s = -math.inf  # udpin: the last valid frame of our vehicle from self.peer
        self.peer_changes_refused = 0
        # the metrics window (the profile and a margin), not the session: a long flight stays flat
        window_s = st.profile_duration_s + 60.0
        self.ticks: deque = deque(maxlen=int(window_s * st.control_rate_hz))
        self.samples: deque = deque(maxlen=int(window_s * st.telemetry_rate_hz))
        self.tick_count = 0
        self.sample_count = 0
        self.stale_samples = 0
        self.vehicle_mode: int | None = None
        self.telemetry_requested = False
        self.arrivals: deque = deque(maxlen=1000)
        self.pilot_endpoint = pilot_endpoint
        self.manual = ManualControlInput(cfg.pilot.stick_full_scale_rad)
        self.stop = asyncio.Event()
        self.errors = 0
        self.tick_lateness_s: list[float] = []
        self.latency_s = Ring(20_000)  # tick start -> command handed to the socket
        self.tick_jitter_s = Ring(20_000)  # control tick start - its deadline
        self.sample_to_command_s = Ring(20_000)  # telemetry datagram in -> command out
        self._used_arrival: float | None = None
        self.estimate = LinkEstimate(False, cfg.link.uplink_delay_s, cfg.link.downlink_delay_s, float("nan"))

    # ---- helpers ----------------------------------------------------------------------
    def now(self) -> float:
        return self.clock() - self.t0

    def event(self, text: str, level: str = "INFO", key: str | None = None) -> None:
        """Log, display and print one event; the same ``key`` (default: the text) again within
        a few seconds is only counted on the first entry (rps_gcs.events)."""
        t = self.now()
        if self.event_log.add(t, text, level, key) is None:
            return
        self.display.log_event(t, text, level)
        print(f"[rps-gcs {t:8.3f}] {level}: {text}", flush=True)

    def _send(self) -> None:
        frames = self.ep.take_frames()
        if not frames:
            return
        self._transmit(frames)
        self._log_frames(frames)  # after the frames are out: a file error must not stop commanding

    def _transmit(self, frames: list[bytes]) -> None:
        kind = self.conn.kind
        if kind in ("tcp", "tcpin"):
            if self.writer is not None and not self.writer.is_closing():
                if self.writer.transport.get_write_buffer_size() > TCP_WRITE_BUFFER_LIMIT:
                    self.ep.counters.tx_dropped += len(frames)
                    return
                self.writer.write(b"".join(frames))
            return
        if kind == "serial":
            if self.serial is not None:
                try:
                    self.serial.write(b"".join(frames))
                except OSError:
                    self.errors += 1
            return
        if self.transport is None:
            return
        dest = self.peer if kind == "udpin" else (self.conn.host, self.conn.port)
        if dest is None:
            return  # udpin: nobody to talk to until the vehicle speaks
        for fr in frames:
            self.transport.sendto(fr, dest)

    def _follow_peer(self, now: float, addr) -> None:
        if addr == self.peer:
            self._peer_heard_s = now
        elif self.peer is None or now - self._peer_heard_s > PEER_HOLD_S:
            if self.peer is not None:
                self.event(f"udpin: vehicle now at {addr[0]}:{addr[1]} (was {self.peer[0]}:{self.peer[1]})", "WARN")
            self.peer, self._peer_heard_s = addr, now
        else:
            self.peer_changes_refused += 1
            self.event(f"udpin: frames of our vehicle's sysid from {addr[0]}:{addr[1]} while it talks from "
                       f"{self.peer[0]}:{self.peer[1]}: ignored as the reply address (spoofed?)", "WARN",
                       key="peer_changes_refused")

    def _log_frames(self, frames: list[bytes]) -> None:
        try:
            self.tlog.write(time.time(), frames)
        except OSError as exc:
            self._output_failed("gcs.tlog", exc)

    def _output_failed(self, what: str, exc: Exception) -> None:
        """A file could not be written (a full disk, a removed directory): counted, said once,
        and the station keeps flying without that output."""
        n = self.output_errors[what] = self.output_errors.get(what, 0) + 1
        if n == 1:
            why = getattr(exc, "strerror", None) or exc
            self.event(f"{what}: write failed ({why}); commanding continues without it", "ERROR")

    def _flush_display(self) -> None:
        try:
            self.display.flush()
        except (OSError, RuntimeError) as exc:  # rerun: "File-writer thread shut down prematurely"
            self._output_failed("run.rrd", exc)

    def _report_refused_input(self) -> None:
        """One (coalesced) event for telemetry the endpoint refused: non-finite or stamped in
        the future. The counts are in the summary's counters."""
        c = self.ep.counters
        for name, what in (("rx_non_finite", "non-finite telemetry values dropped"),
                           ("rx_future_stamped", "telemetry stamped in the future (by TIMESYNC) refused")):
            n = getattr(c, name)
            if n and n != self._reported.get(name):
                self._reported[name] = n
                self.event(f"{what}: {n} so far", "WARN", key=name)

    # ---- receive ----------------------------------------------------------------------
    def on_datagram(self, data: bytes, addr, stream: bool = False) -> None:
        now = self.now()
        events = self.ep.receive(now, data, stream=stream)
        if self.conn.kind == "udpin" and self.ep.from_target:
            self._follow_peer(now, addr)  # only the vehicle we follow may become the peer, not any sender
        if self.ep.rx_raw:
            raw, self.ep.rx_raw = self.ep.rx_raw, []
            self._log_frames(raw)
        for ev in events:
            self.handle(now, ev)
        self._report_refused_input()
        self._send()  # timesync answers

    def handle(self, now: float, ev) -> None:
        if isinstance(ev, (Kinematics, Load)):
            if self.last_vehicle_t is not None and ev.t_vehicle_s < self.last_vehicle_t - RESTART_JUMP_S:
                self.event(f"vehicle clock went back {self.last_vehicle_t:.1f} s -> {ev.t_vehicle_s:.1f} s: "
                           "vehicle restarted", "WARN")
                self.station.latest = None
                self.ep.sync = type(self.ep.sync)()
                self.asm = Assembler(self.asm.tol_s)
                self.last_vehicle_t = None
                self.estimate = LinkEstimate(False, self.cfg.link.uplink_delay_s, self.cfg.link.downlink_delay_s,
                                             float("nan"))
            self.last_vehicle_t = max(self.last_vehicle_t or ev.t_vehicle_s, ev.t_vehicle_s)
            pair = self.asm.add(ev)
            if pair is not None:
                self.on_sample(now, *pair)
        elif isinstance(ev, Synced):
            self._update_estimate(now)
        elif isinstance(ev, StatusText):
            self.event(f"vehicle: {ev.text}", "WARN" if ev.severity <= 4 else "INFO")
        elif isinstance(ev, VehicleHeartbeat):
            self._on_heartbeat(now, ev)
        elif isinstance(ev, ParamValue):
            self._on_param(ev)
        elif isinstance(ev, CommandAck):
            pass

    def _on_param(self, ev: ParamValue) -> None:
        ad = self.adapter
        if not isinstance(ad, Envelope) or not ad.apply_param(ev.name, ev.value):
            return
        first = ev.name not in self.autopilot_params
        self.autopilot_params[ev.name] = ev.value
        if first and not ad.missing_params() and not self._limits_announced:
            self._limits_announced = True
            lim, guard = ad.limits, ad.stall_guard_mps
            self.event(f"autopilot limits read: pitch [{math.degrees(lim.min_rad):.1f}, "
                       f"{math.degrees(lim.max_rad):.1f}] deg"
                       + (f", stall protection below {guard:.1f} m/s" if guard else ""))

    def _request_params(self, now: float) -> None:
        """Ask for the adapter's parameters until they are all in (bounded)."""
        ad = self.adapter
        if not isinstance(ad, Envelope) or self.ep.target_system is None:
            return
        if not ad.missing_params() and self.param_requests > 0:
            return
        if self.param_requests >= PARAM_REQUESTS_MAX:
            if ad.missing_params() and not self.params_failed:
                self.params_failed = True
                self.event(f"autopilot never reported {', '.join(ad.missing_params())}: not engaging "
                           "(the limits are read, not assumed)", "ERROR")
            return
        self.param_requests += 1
        names = [n for n in ad.params_wanted if n not in self.autopilot_params]
        self.ep.request_params(names, now)

    def _on_heartbeat(self, now: float, ev: VehicleHeartbeat) -> None:
        # the mode repeats at 1 Hz: a lost one-shot STATUSTEXT cannot hide a failsafe
        if ev.custom_mode != self.vehicle_mode:
            if self.vehicle_mode is not None:
                self.event(f"vehicle mode {self.vehicle_mode} -> {ev.custom_mode} (heartbeat custom_mode)", "WARN")
            self.vehicle_mode = ev.custom_mode
        if self.adapter is None:
            kind = kind_for_autopilot(ev.autopilot)
            if kind is None:
                kind = "rps"
                self.event(f"autopilot type {ev.autopilot} unknown to rps: using the rps adapter "
                           "(set adapter.kind to choose)", "WARN")
            self.adapter = make_adapter(kind, self.cfg.adapter)
        if self.ep.kinematics_source is None:
            self.ep.kinematics_source, self.ep.load_source = self.adapter.kinematics_msg, self.adapter.load_msg
        # pair the halves of one sample within the adapter's tolerance, or half a telemetry
        # period when that is wider (an autopilot whose streams are out of phase still pairs)
        tol = max(self.adapter.pairing_tol_s, 0.5 / self.cfg.station.telemetry_rate_hz)
        if self.asm.paired == 0 and self.asm.tol_s != tol:
            self.asm = Assembler(tol)
        if not self.telemetry_requested:  # the first heartbeat of *our* vehicle (others do not count)
            self.telemetry_requested = True
            self.event(f"vehicle sysid {ev.sysid} (autopilot {ev.autopilot}, mode {ev.custom_mode}) heard; "
                       f"adapter {self.adapter.name}; requesting telemetry")
            self.ep.request_intervals(self.cfg.station.telemetry_rate_hz, self.adapter.wanted, now)
        if not self.cfg.adapter.engage:
            return
        in_mode = self.adapter.is_engaged_mode(ev.custom_mode)
        if self.mode_requests == 0:
            self.mode_before = ev.custom_mode  # what to hand back on exit
        elif in_mode and not self.mode_confirmed:
            self.mode_confirmed = True
            self.event(f"autopilot in the commanded mode (custom_mode {ev.custom_mode})")
        elif self.mode_confirmed and not in_mode and not self.mode_lost:
            self.mode_lost = True  # the pilot (or a failsafe) took over: respect it, do not fight
            self.event(f"autopilot left the commanded mode (custom_mode {ev.custom_mode}); not re-requesting",
                       "WARN")

    def _view(self, gamma_rad: float) -> VehicleView:
        return VehicleView(self.ep.target_system, self.ep.target_component,
                           getattr(self, "speed_mps", self.cfg.predictor.V_mps), gamma_rad, self.ep.pitch_rad,
                           self.ep.roll_rad, self.ep.airspeed_mps)

    def _request_mode(self, now: float, view: VehicleView) -> None:
        if (not self.cfg.adapter.engage or self.mode_confirmed or self.mode_lost or self.aborted
                or self.mode_requests >= MODE_REQUESTS_MAX or now < self.next_mode_request_s
                or now - self.engaged_at < self.adapter.mode_delay_s):
            return
        frames = self.adapter.engage_frames(view)
        if not frames:
            self.mode_confirmed = True
            return
        self.mode_requests += 1
        self.next_mode_request_s = now + MODE_REQUEST_PERIOD_S
        for m in frames:
            self.ep.send(now, m)
        self.event(f"engage: requesting the {self.adapter.name} control mode (try {self.mode_requests})")
        if self.mode_requests == MODE_REQUESTS_MAX:
            self.event("engage: last mode request; if the autopilot refuses, it keeps its own mode", "WARN")

    def _disengage(self) -> None:
        """On exit (and on an internal error): hand the previous mode back (only if we changed
        it), once."""
        if self.adapter is None or self.mode_requests == 0 or self.ep.target_system is None:
            return
        if self._handed_back:
            return
        self._handed_back = True
        frames = self.adapter.disengage_frames(self._view(0.0), self.mode_before)
        for _ in range(2):  # the link may lose one
            for m in frames:
                self.ep.send(self.now(), m)
        if frames:
            self.event(f"disengage: handing back custom_mode {self.mode_before}")
        else:
            self.event("disengage: no mode to hand back; the autopilot's command timeout takes over")
        self._send()

    def _update_estimate(self, now: float) -> None:
        best, latest = self.ep.sync.best(now), self.ep.sync.latest()
        if best is None or latest is None:
            return
        down = self.estimate.downlink_s
        if self.station.latest is not None:
            down = max(now - self.station.latest.t_meas_s, 0.0) if self.estimate.valid else down
        up = max(latest.rtt_s - down, 0.0)
        self.estimate = LinkEstimate(True, up, down, latest.rtt_s)

    def on_sample(self, now: float, t_vehicle: float, gamma: float, n_y: float, speed: float) -> None:
        best = self.ep.sync.best(now)
        if best is not None:
            t_meas = t_vehicle + best.offset_s
        else:
            t_meas = now - self.cfg.link.downlink_delay_s
        # the link is alive whatever order samples come in; the predictor takes only the newest
        if self.last_arrival is not None and self.failsafe:
            self.failsafe = False
            self.event("telemetry regained: normal control resumes")
        self.last_arrival = now
        self.arrivals.append(now)
        # the longitudinal model's load is the body load's vertical-plane part, V gamma_dot = g (n cos(phi) - cos(gamma)):
        # in a banked turn (an autopilot's loiter before engaging) n_z ~ 1/cos(phi) is not a climb
        roll = self.ep.roll_rad if self.ep.roll_rad is not None and math.isfinite(self.ep.roll_rad) else 0.0
        if not self.station.ingest(Telemetry(t_meas, now, gamma, n_y * math.cos(roll))):
            self.stale_samples += 1
            return  # duplicate or older than what we have: recognised by its timestamp
        self.speed_mps = speed
        self.sample_count += 1
        if self.engaged_at is None or now - self.engaged_at <= self.cfg.station.profile_duration_s + 10.0:
            self.samples.append((t_meas, gamma, n_y))  # the metrics window only: memory stays flat
        if best is not None:
            age = now - t_meas
            self.estimate = LinkEstimate(True, max(self.estimate.rtt_s - age, 0.0)
                                         if math.isfinite(self.estimate.rtt_s) else self.estimate.uplink_s,
                                         age, self.estimate.rtt_s)
        self.display.log_scalars(now, {"fpa/delayed": gamma * DEG, "ny/delayed": n_y - 1.0})

    # ---- control ----------------------------------------------------------------------
    def adapter_missing_params(self) -> tuple[str, ...]:
        ad = self.adapter
        return ad.missing_params() if isinstance(ad, Envelope) else ()

    def _stall_event(self, ad) -> None:
        now_protecting = isinstance(ad, Envelope) and ad.protecting
        if now_protecting != self.protecting:
            self.protecting = now_protecting
            if now_protecting:
                self.event(f"STALL PROTECTION: airspeed {self.ep.airspeed_mps:.1f} m/s below "
                           f"{ad.stall_guard_mps:.1f} m/s: wings level, nose down, full thrust", "ERROR")
            else:
                self.event(f"stall protection ended: airspeed {self.ep.airspeed_mps:.1f} m/s; the station flies again",
                           "WARN")

    def control_tick_guarded(self) -> None:
        """The control tick; an internal error while engaged hands control back and stops
        commanding for the rest of the run (a bug must never keep flying a real vehicle)."""
        if self.aborted:
            return
        try:
            self.control_tick()
        except Exception as exc:
            if self.engaged_at is not None and self.adapter is not None and not self.adapter.holds_on_silence:
                self.aborted = True
                self.event(f"internal error while engaged ({exc!r}): handing control back, no more commands",
                           "ERROR")
                try:
                    self._disengage()
                except Exception as exc2:  # noqa: BLE001 - reported, the run goes on
                    self.event(f"hand-back failed: {exc2!r}", "ERROR")
            raise

    def control_tick(self) -> None:
        t_in = self.clock()
        st = self.cfg.station
        # station time on the tick grid: the command history then has equal segments (one
        # matrix product in the predictor) instead of one per scheduler-jittered interval
        period = 1.0 / st.control_rate_hz
        now = round(self.now() / period) * period
        if self.engaged_at is None:
            # engage once telemetry flows at the requested rate (half of it within 0.5 s)
            if self.station.latest is None or sum(1 for a in self.arrivals if now - a <= 0.5) < \
                    0.25 * st.telemetry_rate_hz:
                return
            if self.cfg.predictor.horizon == "measured" and not self.estimate.valid:
                return
            if self.adapter is None or (self.cfg.adapter.engage and self.adapter_missing_params()):
                return  # a real autopilot's own limits first (bounded: see _request_params)
            self.engaged_at = now
            self.event(f"engaged: {self.cfg.controller.kind} / {self.cfg.predictor.kind} "
                       f"({self.cfg.predictor.horizon} horizon) at {st.control_rate_hz:g} Hz")
        ad = self.adapter
        if ad is None or self.ep.target_system is None:
            return
        silent = self.last_arrival is None or now - self.last_arrival > st.failsafe_timeout_s
        if silent and not self.failsafe:
            self.failsafe = True
            if ad.holds_on_silence:
                self.event(f"failsafe: telemetry silent for > {st.failsafe_timeout_s} s, commanding 1 g level",
                           "ERROR")
            else:
                self.event(f"failsafe: telemetry silent for > {st.failsafe_timeout_s} s, stopped streaming "
                           f"commands: the autopilot's own timeout and failsafe take over", "ERROR")
        tau = now - self.engaged_at
        if self.cfg.pilot.source == "manual_control":
            raw = self.manual.theta_c_rad or 0.0  # no stick yet: hold level
        else:
            raw = raw_command(self.cfg.reference.profile, min(tau, st.profile_duration_s))
        tick = self.station.tick(now, raw, self.estimate, hold=self.failsafe)
        speed = getattr(self, "speed_mps", self.cfg.predictor.V_mps)
        n_yc = 1.0 + tick.u_g
        if self.command_override is not None and not self.failsafe:  # rps-ident's open-loop excitation
            n_yc = self.command_override(tau, tick)
        view = VehicleView(self.ep.target_system, self.ep.target_component, speed, tick.theta_pred_rad,
                           self.ep.pitch_rad, self.ep.roll_rad, self.ep.airspeed_mps)
        if self.failsafe and not ad.holds_on_silence:
            if self.streaming:
                ad.reset()
                self.streaming = False
            msgs = []
        else:
            msgs = ad.command_frames(now, n_yc, view)
            self.streaming = bool(msgs)
        self._stall_event(ad)
        for m in msgs:
            self.ep.send(now, m)
        theta_cmd = getattr(ad, "theta_cmd_rad", None)
        if msgs and theta_cmd is not None:
            self.pitch_cmds.append(theta_cmd)
        self._request_mode(now, view)
        self._send()
        t_out = self.clock()
        self.latency_s.append(t_out - t_in)
        latest = self.station.latest
        if latest is not None and latest.t_arrival_s != self._used_arrival:  # first use of this sample
            self._used_arrival = latest.t_arrival_s
            self.sample_to_command_s.append(t_out - self.t0 - latest.t_arrival_s)
        self.tick_count += 1
        if tau <= st.profile_duration_s + 10.0:
            self.ticks.append((tau, now, tick.theta_ref_rad, n_yc, tick.lambda_hat, tick.s))
        self.display.log_scalars(now, {
            "fpa/ref": tick.theta_ref_rad * DEG, "fpa/predicted": tick.theta_pred_rad * DEG,
            "ny/predicted": tick.n_y_pred_g, "ctrl/s": tick.s, "ctrl/lambda_hat": tick.lambda_hat,
            "ctrl/n_yc": n_yc, "link/telemetry_age_s": tick.telemetry_age_s,
            "link/uplink_s": self.estimate.uplink_s if self.estimate.valid else float("nan"),
            "link/downlink_s": self.estimate.downlink_s if self.estimate.valid else float("nan"),
            "link/loss": self._loss(now),
        })

    def _loss(self, now: float) -> float:
        n = sum(1 for a in self.arrivals if now - a <= 1.0)
        return max(0.0, 1.0 - n / self.cfg.station.telemetry_rate_hz)

    # ---- loops ------------------------------------------------------------------------
    async def _every(self, period_s: float, fn, lateness: Ring | None = None) -> None:
        nxt = self.clock()
        while not self.stop.is_set():
            if lateness is not None:
                lateness.append(self.clock() - nxt)
            try:
                fn()
            except Exception as exc:  # a bug must be visible, and must not stop the station
                self.errors += 1
                if self.errors <= 10:
                    self.event(f"internal error in {getattr(fn, '__name__', fn)}: {exc!r}", "ERROR")
            nxt += period_s
            delay = nxt - self.clock()
            if delay < 0:  # overrun: count it, skip the missed ticks, no burst
                self.tick_lateness_s.append(-delay)
                nxt = self.clock()
                delay = 0.0
            try:
                await asyncio.wait_for(self.stop.wait(), delay)
            except asyncio.TimeoutError:
                pass

    def _housekeeping(self) -> None:
        now = self.now()
        self.ep.heartbeat(now)
        # ask again while telemetry comes slower than half the rate asked for (a lost request,
        # a rebooted vehicle, or only its 1 Hz defaults so far)
        slow = sum(1 for a in self.arrivals if now - a <= 1.0) < 0.5 * self.cfg.station.telemetry_rate_hz
        if self.ep.target_system is not None and self.adapter is not None and slow:
            self.ep.request_intervals(self.cfg.station.telemetry_rate_hz, self.adapter.wanted, now)
        if self.cfg.adapter.engage:
            self._request_params(now)
        self._send()

    def _timesync(self) -> None:
        if self.ep.target_system is not None:
            self.ep.timesync_request(self.now())
            self._send()

    async def _stop_when_done(self, after_engaged_s: float, engage_timeout_s: float) -> None:
        """Stop ``after_engaged_s`` after engagement, or when engagement never came."""
        while not self.stop.is_set():
            now = self.now()
            if (self.engaged_at is None and now > engage_timeout_s) or \
                    (self.engaged_at is not None and now - self.engaged_at >= after_engaged_s):
                self.stop.set()
                return
            await asyncio.sleep(0.1)

    async def run(self, duration_s: float | None = None, stop_after_engaged_s: float | None = None,
                  engage_timeout_s: float = 120.0) -> dict:
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                loop.add_signal_handler(sig, self.stop.set)
            except (NotImplementedError, RuntimeError):
                pass
        closers = await self._open(loop)
        reserve_space(self.out / "summary.json.tmp")
        pilot_transport = None
        if self.pilot_endpoint is not None:
            pe = self.pilot_endpoint
            pilot_transport, _ = await loop.create_datagram_endpoint(
                lambda: _Udp(lambda data, addr: self.manual.receive(self.now(), data)), local_addr=(pe.host, pe.port))
            self.event(f"pilot stick: MANUAL_CONTROL on udpin:{pe.host}:{pe.port}")
        self.event(f"listening on {self.conn.kind}:{self.conn.host}:{self.conn.port}; writing {self.out}")
        st = self.cfg.station
        tasks = [asyncio.create_task(self._every(1.0 / st.control_rate_hz, self.control_tick_guarded,
                                                 self.tick_jitter_s)),
                 asyncio.create_task(self._every(1.0 / st.heartbeat_hz, self._housekeeping)),
                 asyncio.create_task(self._every(1.0 / st.timesync_hz, self._timesync)),
                 asyncio.create_task(self._every(1.0, self._flush_display))]
        if stop_after_engaged_s is not None:
            tasks.append(asyncio.create_task(self._stop_when_done(stop_after_engaged_s, engage_timeout_s)))
        try:
            if duration_s:
                try:
                    await asyncio.wait_for(self.stop.wait(), duration_s)
                except asyncio.TimeoutError:
                    pass
            else:
                await self.stop.wait()
        finally:
            self.stop.set()
            await asyncio.gather(*tasks, return_exceptions=True)
            try:
                self._disengage()
                if self.writer is not None and not self.writer.is_closing():
                    await asyncio.wait_for(self.writer.drain(), 1.0)
            except Exception as exc:  # the link is gone: nothing more to hand back
                self.event(f"disengage failed: {exc!r}", "WARN")
            for close in closers:
                close()
            if pilot_transport is not None:
                pilot_transport.close()
            self.tlog.close()
            summary = self.summary()
            try:
                write_json_atomic(self.out / "summary.json", summary)
            except OSError as exc:  # the flight is over; say so and still hand the summary back
                print(f"rps-gcs: {self.out / 'summary.json'}: not written: {exc.strerror or exc}", flush=True)
            try:
                self.display.close()
            except (OSError, RuntimeError) as exc:
                self._output_failed("run.rrd", exc)
        return summary

    # ---- transports -------------------------------------------------------------------
    async def _open(self, loop) -> list:
        """Open the connection; returns the functions that close it."""
        c = self.conn
        if c.kind in ("udpin", "udpout"):
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            # a deep receive buffer: a burst (or a flood of garbage to parse) must not cost
            # telemetry to socket-buffer overflow while the loop is busy
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RCVBUF_BYTES)
            if c.kind == "udpin":
                sock.bind((c.host, c.port))
            else:
                sock.bind(("127.0.0.1" if c.host.startswith("127.") else "0.0.0.0", 0))
            self.transport, _ = await loop.create_datagram_endpoint(lambda: _Udp(self.on_datagram), sock=sock)
            return [self.transport.close]
        if c.kind == "tcpin":
            server = await asyncio.start_server(self._tcp_session, c.host, c.port)
            return [self._close_writer, server.close]
        if c.kind == "tcp":
            task = asyncio.create_task(self._tcp_connect_loop())
            return [self._close_writer, task.cancel]
        if c.kind == "serial":
            import serial  # pyserial, only when a serial device is used

            self.serial = serial.Serial(c.host, c.port, timeout=0, write_timeout=0)
            fd = self.serial.fileno()
            loop.add_reader(fd, self._serial_readable)
            return [lambda: loop.remove_reader(fd), self.serial.close]
        raise ValueError(f"rps-gcs does not speak {c.kind}")

    def _serial_readable(self) -> None:
        try:
            data = self.serial.read(4096)
        except OSError as exc:
            self.errors += 1
            self.event(f"serial read failed: {exc!r}", "ERROR")
            return
        if data:
            self.on_datagram(data, None, stream=True)

    def _close_writer(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None

    async def _tcp_session(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        """One TCP stream (an accepted client, or our own connection): the newest one wins."""
        self._close_writer()
        self.writer = writer
        self.event(f"tcp: connected to {writer.get_extra_info('peername')}")
        try:
            while not self.stop.is_set():
                data = await reader.read(65536)
                if not data:
                    break
                self.on_datagram(data, None, stream=True)
        except (ConnectionError, OSError):
            pass
        finally:
            if self.writer is writer:
                self.writer = None
                self.event("tcp: connection closed", "WARN")
            writer.close()

    async def _tcp_connect_loop(self) -> None:
        c = self.conn
        warned = False
        while not self.stop.is_set():
            try:
                reader, writer = await asyncio.open_connection(c.host, c.port)
            except OSError as exc:
                if not warned:
                    self.event(f"tcp:{c.host}:{c.port}: {exc.strerror or exc}; retrying every {TCP_RETRY_S} s",
                               "WARN")
                    warned = True
                await asyncio.sleep(TCP_RETRY_S)
                continue
            await self._tcp_session(reader, writer)
            await asyncio.sleep(TCP_RETRY_S)

    # ---- summary ----------------------------------------------------------------------
    def summary(self) -> dict:
        cfg = self.cfg
        p = self.station.predictor
        best = self.ep.sync.best(self.now())
        out = {
            "controller": cfg.controller.kind, "predictor": cfg.predictor.kind,
            "predictor_horizon_mode": cfg.predictor.horizon,
            "uplink_delay_s": cfg.link.uplink_delay_s, "downlink_delay_s": cfg.link.downlink_delay_s,
            "predictor_horizon_s": p.horizon_s, "control_rate_hz": cfg.station.control_rate_hz,
            "measured_rtt_s": best.rtt_s if best else None,
            "measured_uplink_s": self.estimate.uplink_s if self.estimate.valid else None,
            "measured_downlink_s": self.estimate.downlink_s if self.estimate.valid else None,
            "clock_offset_s": best.offset_s if best else None,
            "lambda_hat_final": (self.station.spasm.lambda_hat if self.station.spasm else None),
            "Phi": p.Phi.tolist(), "Theta": p.Theta.tolist(),
            "engaged_at_s": self.engaged_at, "ticks": self.tick_count, "telemetry_samples": self.sample_count,
            "stale_samples": self.stale_samples,
            "non_finite_ticks": self.station.non_finite_ticks,
            "events": self.events,
            "events_coalesced": self.event_log.coalesced, "events_dropped": self.event_log.dropped,
            "output_errors": dict(self.output_errors), "tlog_frames_dropped": self.tlog.dropped,
            "peer_changes_refused": self.peer_changes_refused,
            "counters": asdict(self.ep.counters),
            "adapter": self.adapter.name if self.adapter else None,
            "adapter_clamped": getattr(self.adapter, "clamped", None),
            "adapter_rejected_non_finite": getattr(self.adapter, "rejected_nonfinite", None),
            "stall_protections": getattr(self.adapter, "protections", None),
            "autopilot_params": dict(self.autopilot_params),
            "speed_hold": (asdict(self.adapter.speed_hold.p)
                           if getattr(self.adapter, "speed_hold", None) is not None else None),
            "reference": asdict(cfg.reference), "profile_duration_s": cfg.station.profile_duration_s,
            "station_model": {"V_mps": cfg.predictor.V_mps, "T_bar_s": cfg.predictor.T_bar_s,
                              "vehicle_delay_s": cfg.predictor.vehicle_delay_s,
                              "spasm": asdict(cfg.controller.spasm)},
            "aborted": self.aborted,
            "commanded_pitch_rad": ({"min": float(min(self.pitch_cmds)), "max": float(max(self.pitch_cmds)),
                                     "n": len(self.pitch_cmds)} if self.pitch_cmds else None),
            "mode": {"engage": self.cfg.adapter.engage, "requests": self.mode_requests,
                     "confirmed": self.mode_confirmed, "before": self.mode_before, "lost": self.mode_lost,
                     "last_seen": self.ep.vehicle_custom_mode},
            "signing": ({"enabled": True, **self.ep.signing_counters.as_dict()} if self.ep.signing_key
                        else {"enabled": False}),
            "control_tick_overruns": len(self.tick_lateness_s),
            "internal_errors": self.errors,
            "manual_control_received": self.manual.received,
            "timing": {name: _pcts(values) for name, values in (
                ("tick_compute_s", self.latency_s), ("tick_jitter_s", self.tick_jitter_s),
                ("sample_to_command_s", self.sample_to_command_s))},
        }
        out.update(self._tracking())
        return out

    def _tracking(self) -> dict:
        if len(self.ticks) < 10 or len(self.samples) < 10:
            return {"status": None}
        tk = np.array(self.ticks)
        sm = np.array(self.samples)
        t_engage = self.engaged_at
        t_tel = sm[:, 0] - t_engage
        tau = tk[:, 0]
        keep = (tau <= self.cfg.station.profile_duration_s) & (tau <= t_tel.max()) & (tau >= t_tel.min())
        if keep.sum() < 10:
            return {"status": None}
        order = np.argsort(t_tel)
        theta = np.interp(tau[keep], t_tel[order], sm[order, 1])
        m = tracking_metrics(tau[keep], tk[keep, 2], theta, tk[keep, 3])
        m["metrics_window_s"] = float(tau[keep][-1])
        return m
