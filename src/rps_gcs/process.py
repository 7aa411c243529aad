"""rps-gcs: the ground-station process. A thin asyncio shell around the pure cores.

One control tick reads like the loop it is: clock → endpoint (what the vehicle sent, already
taken in by ``Intake``) → ``Station`` (prediction and control) → the autopilot adapter (what
n_yc looks like on the wire) → endpoint → transport → outputs. The parts:

- ``shell.transport``: the byte pipes (udpin, udpout, tcp, tcpin, serial);
- ``session.intake``: received MAVLink → paired samples on the station clock;
- ``session.link``: arrivals, loss, the telemetry failsafe, the one link-delay estimate;
- ``session.handover`` / ``session.engagement``: adapter choice, limits, mode hand-over;
- ``session.record`` and ``summary``: what the run reports; ``shell.outputs``: what it writes;
- ``session.pilot_seat``: who flies (profile, stick, pilot model); ``shell.hud_feed``: the HUD;
- ``session.snapshot``: the station at one instant, frozen (``snapshot_of``): what the HUD, the
  status line, the engagement check and the summary read, never the process's parts.

A real autopilot (adapter ``ardupilot`` or ``px4``) is never commanded 1 g by the station when
telemetry stops: the station stops streaming so the autopilot's own timeout and failsafe act.
Only the ``rps`` adapter keeps the ground-side 1 g hold.

The station knows its own time (``session.health``): telemetry older than the age bound
(``station.max_sample_age_s``) is treated as that silence, a measured link that does not add up
is ``link suspect`` and not flown, and control ticks or datagram reads that run late make it say
``station overloaded``. It engages only with a TIMESYNC clock offset, fresh telemetry and a
consistent link.
"""

from __future__ import annotations

import asyncio
import functools
import math
import signal
import sys
import time
from pathlib import Path

from rps_gcs.adapters import VehicleView, make_adapter
from rps_gcs.config.gcs import GcsFile, sample_age_bound_s
from rps_gcs.connection import Endpoint
from rps_gcs.mavlink import signing
from rps_gcs.mavlink.endpoint import GcsEndpoint
from rps_gcs.realtime import RealtimeMode, RealtimeRequest, enter_realtime
from rps_gcs.session.budget import RatePlan, end_notices, link_budget, plan_rates
from rps_gcs.session.checks import RunChecks, pilot_notices, signing_notices
from rps_gcs.session.handover import Handover
from rps_gcs.session.health import Health
from rps_gcs.session.intake import Intake
from rps_gcs.session.link import LinkMonitor
from rps_gcs.session.pilot_seat import PilotSeat
from rps_gcs.session.readiness import found
from rps_gcs.session.record import FlightRecord
from rps_gcs.session.snapshot import StationSnapshot
from rps_gcs.shell.console import Console
from rps_gcs.shell.hud_feed import HudFeed
from rps_gcs.shell.loops import every
from rps_gcs.shell.outputs import Outputs
from rps_gcs.shell.tick_record import tick_scalars
from rps_gcs.shell.transport import OpenError, make_transport, open_datagrams, opened
from rps_gcs.station import Station, StationTick
from rps_gcs.summary import RunParts, flight_summary

STREAM_WATCH_S = 0.05  # how often the station looks for samples that stopped (StreamWatch)
ADAPTER_KINDS = ("rps", "ardupilot", "px4")  # adapter.kind = "auto": any of them may be chosen


def fit_telemetry(cfg: GcsFile, endpoint: Endpoint, signed: bool) -> tuple[GcsFile, RatePlan]:
    """The config with the telemetry rate that fits the link's budget (rps_gcs.session.budget),
    and the plan saying so; the configured rate where the link's bytes/s are not known."""
    st, link = cfg.station, cfg.link
    kinds = ADAPTER_KINDS if cfg.adapter.kind == "auto" else (cfg.adapter.kind,)
    wanted = tuple(make_adapter(k, cfg.adapter).wanted for k in kinds)
    plan = plan_rates(st.telemetry_rate_hz, wanted, link_budget(endpoint.kind, endpoint.port, link.bandwidth_Bps),
                      link.telemetry_share, st.control_rate_hz, st.heartbeat_hz, st.timesync_hz, signed)
    if plan.rate_hz == st.telemetry_rate_hz:
        return cfg, plan
    return cfg.model_copy(update={"station": st.model_copy(update={"telemetry_rate_hz": plan.rate_hz})}), plan


def stop_on_signals(loop, stop: asyncio.Event) -> None:
    """SIGINT and SIGTERM end the run cleanly (hand-back, summary, recording closed)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(sig, stop.set)
        except (NotImplementedError, RuntimeError):  # not the main thread, or not POSIX
            pass


def enter_station_realtime(request: RealtimeRequest | None, event) -> RealtimeMode:
    """The real-time mode, if asked for; a missing privilege is one warning line on stderr (and a
    WARN event saying the mode is off), and the run goes on."""
    mode = enter_realtime(request, lambda line: print(f"rps-gcs: {line}", file=sys.stderr, flush=True))
    if request is not None:
        event(mode.line(), "INFO" if mode.in_effect else "WARN")
    return mode


async def open_pipes(proc: "GcsProcess", loop):
    """The vehicle's pipe and the pilot's stick socket (returned, or None). One that cannot be
    opened raises OpenError naming its option and address, the outputs closed."""
    pe = proc.pilot_endpoint
    try:
        await opened("--connect", proc.conn, proc.transport.open(loop))
        pilot = pe and await opened("--pilot", pe, open_datagrams(
            loop, lambda data, addr: proc.seat.manual.receive(proc.now(), data), pe.host, pe.port))
    except OpenError:
        try:
            proc.transport.close()
        except Exception:  # noqa: BLE001 - it may never have opened
            pass
        proc.outputs.abandon()
        raise
    if pe is not None:
        proc.event(f"pilot stick: MANUAL_CONTROL on {pe}")
    proc.event(f"listening on {proc.conn}; writing {proc.outputs.out}")
    for text, level, key in proc.rate_plan.notices():
        proc.event(text, level, key)
    c = proc.cfg.controller  # the limits bound the increment over 1 g: say the totals they allow
    proc.event(f"commands n_yc within {1 + c.n_yc_min_g:+.1f} .. {1 + c.n_yc_max_g:+.1f} g total "
               f"(controller.n_yc_min_g / n_yc_max_g = {c.n_yc_min_g:+g} / {c.n_yc_max_g:+g} g over 1 g)")
    c = proc.conn
    for text, level, key in (signing_notices(c.kind, c.host, str(c), proc.ep.signing_key is not None)
                             + pilot_notices(proc.cfg.pilot.source, str(pe) if pe else None)):
        proc.event(text, level, key)
    return pilot


def report_status(proc: "GcsProcess") -> None:
    """Once a second: the console's status line, and the checks of the states a run would keep silent."""
    st = proc.snapshot(proc.now()).status()
    for text, level, key in proc.checks.link(st.t_s, proc.link.estimate):
        proc.event(text, level, key)
    proc.outputs.status(st)


class _Lateness:
    """What ``every`` appends each call's lateness to, handed on to a function."""

    def __init__(self, fn):
        self.append = fn


class GcsProcess:
    def __init__(self, cfg: GcsFile, endpoint: Endpoint, out_dir: Path, viewer: str | None = None,
                 clock=time.monotonic, pilot_endpoint: Endpoint | None = None, signing_key: bytes | None = None,
                 console: Console | None = None):
        if signing_key is None and cfg.signing.key_file:
            signing_key = signing.load_key(cfg.signing.key_file)
        cfg, self.rate_plan = fit_telemetry(cfg, endpoint, signing_key is not None)
        self.cfg, self.conn, self.clock, self.pilot_endpoint = cfg, endpoint, clock, pilot_endpoint
        st = cfg.station
        self.t0 = clock()
        self.stop = asyncio.Event()
        self.outputs = Outputs(out_dir, cfg.display, viewer, self.now,
                               console=console or Console(waiting_on=str(endpoint)))
        self.checks = RunChecks(cfg.link.uplink_delay_s, cfg.link.downlink_delay_s, cfg.predictor.horizon)
        self.ep = GcsEndpoint(st.sysid, st.compid, st.target_system or None, signing_key=signing_key,
                              unix_at_zero_s=time.time())
        self.transport = make_transport(endpoint, self.on_datagram, self.event, self.stop, self.on_datagrams)
        self.age_bound_s = sample_age_bound_s(cfg)
        self.station = Station(cfg.controller, cfg.predictor, cfg.reference, st.control_rate_hz,
                               cfg.link.uplink_delay_s, cfg.link.downlink_delay_s, self.age_bound_s)
        self.link = LinkMonitor(cfg.link.uplink_delay_s, cfg.link.downlink_delay_s, st.telemetry_rate_hz,
                                st.failsafe_timeout_s, cfg.predictor.max_horizon_s - cfg.predictor.vehicle_delay_s)
        self.health = Health()
        self.handover = Handover(cfg.adapter, self.ep, self.event)
        self.record = FlightRecord(st.control_rate_hz, st.telemetry_rate_hz, st.profile_duration_s)
        self.intake = Intake(cfg, self.ep, self.station, self.link, self.handover, self.event)
        self.seat = PilotSeat(cfg)  # the profile, a MANUAL_CONTROL stick or the pilot model
        self.hud = HudFeed(cfg.display.hud_rate_hz, st.failsafe_timeout_s, self.outputs.hud)
        self.last_tick: StationTick | None = None  # the newest control tick (what the HUD shows, the pilot sees)
        self.last_n_yc: float | None = None  # the command it sent, total g
        self.realtime: RealtimeMode | None = None  # the real-time mode run() entered (None before)
        self.command_override = None  # (tau_s, StationTick) -> n_yc: rps-ident flies its excitation
        self.streaming = False  # command frames are going out (a real autopilot: stopped on failsafe)
        self.errors = 0  # internal errors caught by the loops
        self._used_arrival: float | None = None
        self._slot_s = -math.inf  # the grid time the last control tick ran at

    def now(self) -> float:
        return self.clock() - self.t0

    def event(self, text: str, level: str = "INFO", key: str | None = None) -> None:
        self.outputs.event(text, level, key)

    def _send(self) -> None:
        frames = self.ep.take_frames()
        if frames:
            self.ep.counters.tx_dropped += self.transport.send(frames)
            self.outputs.frames(frames)  # after the frames are out: a file error must not stop commanding

    def on_datagram(self, data: bytes, addr, stream: bool = False) -> None:
        take_in(self, self.now(), [(data, addr, 0.0)], stream)
        self._send()  # timesync answers

    def on_datagrams(self, batch: list) -> None:
        """One wake-up's datagrams (data, addr, seconds each waited in the kernel)."""
        now = self.now()
        self.health.late(now, max(late for _, _, late in batch), "datagram reads")
        try:
            take_in(self, now, batch, False)
        except Exception as exc:  # noqa: BLE001 - a bug must be visible and must not stop the reads
            self._loop_error(self.on_datagrams, exc)
        self._send()  # timesync answers

    def _view(self, gamma_rad: float) -> VehicleView:
        v = self.intake.vehicle
        return VehicleView(self.ep.target_system, self.ep.target_component, self.intake.speed_mps, gamma_rad,
                           v.pitch_rad, v.roll_rad, v.airspeed_mps)

    def snapshot(self, now: float) -> StationSnapshot:
        """The station at ``now``, frozen: what the HUD, the status line and the summary read."""
        return snapshot_of(self, now)

    # ---- control ----------------------------------------------------------------------
    def control_tick_guarded(self) -> None:
        """The control tick; an internal error while engaged hands control back and stops
        commanding for the rest of the run (a bug must never keep flying a real vehicle)."""
        e = self.handover.engagement
        if e.aborted:
            return
        try:
            self.control_tick()
        except Exception as exc:
            ad = self.handover.adapter
            if e.engaged and ad is not None and not ad.holds_on_silence:
                e.abort()
                self.event(f"internal error while engaged ({exc!r}): handing control back, no more commands",
                           "ERROR")
                try:
                    self._hand_back()
                except Exception as exc2:  # noqa: BLE001 - reported, the run goes on
                    self.event(f"hand-back failed: {exc2!r}", "ERROR")
            raise
        self.hud.after_tick(self.now(), self.snapshot)  # after the command is out; a display error is the loop's

    def control_tick(self) -> None:
        t_in = self.clock()
        # station time on the tick grid: the command history then has equal segments (one
        # matrix product in the predictor) instead of one per scheduler-jittered interval
        period = 1.0 / self.cfg.station.control_rate_hz
        now = round(self.now() / period) * period
        if now <= self._slot_s:  # a wake-up more than a period late lands on the slot just flown
            return  # (every() then calls at once): that tick is done, one per station time
        self._slot_s = now
        watch(self, now)
        if not self._engaged(now) or self.ep.target_system is None:
            return
        check_failsafe(self, now)
        tau = now - self.handover.engagement.engaged_at_s
        raw, u_pilot = self.seat.inputs(tau, self.last_tick)
        tick = self.station.tick(now, raw, self.link.estimate, u_pilot_g=u_pilot,  # held while the autopilot rolls out
                                 hold=self.link.failsafe or not self.handover.adapter.flying_pitch)
        n_yc = 1.0 + tick.u_g
        failsafe = self.link.failsafe or tick.stale  # a stale sample is telemetry loss
        if self.command_override is not None and not failsafe:  # rps-ident's open-loop excitation
            n_yc = self.command_override(tau, tick)
        view = self._view(tick.theta_pred_rad)
        self._command(now, n_yc, view, failsafe)
        self.handover.request_mode(now, view)
        self._send()
        record_tick(self, t_in, now, tau, tick, n_yc)

    def _engaged(self, now: float) -> bool:
        """Engage once telemetry flows at the requested rate, the vehicle's clock is known
        (TIMESYNC), the newest sample is fresh, the measured link adds up, the measured horizon
        (if used) is known and the adapter has what it needs (the autopilot's limits, bounded)."""
        e = self.handover.engagement
        if e.engaged:
            return True
        if self.snapshot(now).waiting_for:
            return False
        e.engage(now)
        words, in_failsafe = take_over(self, now)
        self.event(f"engaged: {self.cfg.controller.kind} / {self.cfg.predictor.kind} "
                   f"({self.cfg.predictor.horizon} horizon) at {self.cfg.station.control_rate_hz:g} Hz; samples "
                   f"older than {self.age_bound_s:.2f} s are not flown (station.max_sample_age_s); {words}",
                   "WARN" if in_failsafe else "INFO")
        return True

    def _command(self, now: float, n_yc: float, view: VehicleView, failsafe: bool) -> None:
        ad = self.handover.adapter
        if failsafe and not ad.holds_on_silence:
            if self.streaming:
                ad.reset()
                self.streaming = False
            msgs = []
        else:
            msgs = ad.command_frames(now, n_yc, view)
            self.streaming = bool(msgs)
        self.handover.stall_notice(view.airspeed_mps)
        for m in msgs:
            self.ep.send(now, m)
        if msgs and ad.theta_cmd_rad is not None:
            self.record.commanded_pitch(ad.theta_cmd_rad)

    def _hand_back(self) -> None:
        self.handover.hand_back(self.now(), self._view(0.0))
        self._send()

    # ---- the slower duties --------------------------------------------------------------
    def _housekeeping(self) -> None:
        now = self.now()
        self.ep.heartbeat(now)
        # ask again while telemetry comes at under half the rate asked for (only 1 Hz defaults so far)
        ad = self.handover.adapter
        if self.ep.target_system is not None and ad is not None and self.link.slow(now):
            self.ep.request_intervals(self.cfg.station.telemetry_rate_hz, ad.wanted, now)
        self.handover.request_params(now)
        self._send()

    def _timesync(self) -> None:
        if self.ep.target_system is not None:
            self.ep.timesync_request(self.now())
            self._send()

    def _loop_error(self, fn, exc: Exception) -> None:
        self.errors += 1
        if self.errors <= 10:
            self.event(f"internal error in {getattr(fn, '__name__', fn)}: {exc!r}", "ERROR")

    def _overrun(self, late_s: float) -> None:
        self.record.overruns += 1

    def _tick_late(self, late_s: float) -> None:
        self.record.jitter_s.append(late_s)
        self.health.late(self.now(), late_s, "control ticks")

    # ---- the run ----------------------------------------------------------------------
    def _tasks(self, stop_after_engaged_s: float | None, engage_timeout_s: float) -> list[asyncio.Task]:
        st = self.cfg.station

        def periodic(period_s, fn, lateness=None, on_overrun=None):
            return asyncio.create_task(every(period_s, fn, self.stop, self.clock, self._loop_error, lateness,
                                             on_overrun))

        tasks = [periodic(1.0 / st.control_rate_hz, self.control_tick_guarded, _Lateness(self._tick_late),
                          self._overrun),
                 periodic(1.0 / st.heartbeat_hz, self._housekeeping),
                 periodic(STREAM_WATCH_S, lambda: self.intake.watch_streams(self.now()) and self._send()),
                 periodic(1.0 / st.timesync_hz, self._timesync),
                 periodic(1.0, self.outputs.flush),
                 periodic(1.0, functools.partial(report_status, self))]
        if stop_after_engaged_s is not None:
            tasks.append(asyncio.create_task(stop_when_done(self, stop_after_engaged_s, engage_timeout_s)))
        return tasks

    async def run(self, duration_s: float | None = None, stop_after_engaged_s: float | None = None,
                  engage_timeout_s: float = 120.0, realtime: RealtimeRequest | None = None) -> dict:
        loop = asyncio.get_running_loop()
        stop_on_signals(loop, self.stop)
        pilot = await open_pipes(self, loop)
        self.realtime = enter_station_realtime(realtime, self.event)  # after start-up, before the loops
        tasks = self._tasks(stop_after_engaged_s, engage_timeout_s)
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
            summary = await self._shutdown(pilot)
        return summary

    async def _shutdown(self, pilot) -> dict:
        try:
            self._hand_back()
            await self.transport.drain()
        except Exception as exc:  # the link is gone: nothing more to hand back
            self.event(f"disengage failed: {exc!r}", "WARN")
        self.transport.close()
        if pilot is not None:
            pilot.close()
        for text, level, key in self.checks.at_end(self.ep.target_system is not None, str(self.conn)):
            self.event(text, level, key)
        summary = self.summary()
        lb = summary["link_budget"]
        for text, level, key in end_notices(self.rate_plan, lb["rx_Bps"], lb["samples_per_s"],
                                            summary["measured_downlink_s"], self.cfg.link.downlink_delay_s):
            self.event(text, level, key)
        self.outputs.close(summary)
        return summary

    def summary(self) -> dict:
        return flight_summary(self.snapshot(self.now()), run_parts(self))


def run_parts(proc: GcsProcess) -> RunParts:
    """The parts the summary reports over the whole run."""
    return RunParts(proc.cfg, proc.station, proc.ep, proc.link, proc.transport, proc.handover, proc.seat,
                    proc.record, proc.intake.counts, proc.health, proc.outputs, proc.intake.stream_watch.requests,
                    proc.errors + proc.transport.errors, proc.realtime, proc.age_bound_s, proc.rate_plan)


def take_in(proc: GcsProcess, now: float, batch: list, stream: bool) -> None:
    """What the vehicle sent (``batch``: data, address, seconds each waited in the kernel) taken
    in: the frames into the tlog, the samples taken into the flight record and the display."""
    rec = proc.record
    for _, _, late_s in batch:
        rec.read_late_s.append(late_s)
    try:
        taken = proc.intake.receive_batch(now, batch, stream, proc.transport)
    finally:
        raw = proc.ep.take_received()
        if raw:
            proc.outputs.frames(raw)
    engaged = proc.handover.engagement.engaged_at_s
    for s in taken:
        rec.sample(None if engaged is None else s.t_arrival_s - engaged, s.t_meas_s, s.gamma_rad, s.n_y_g, engaged)
        proc.outputs.scalars(s.t_arrival_s, {"fpa/delayed": math.degrees(s.gamma_rad), "ny/delayed": s.n_y_g - 1.0})


def snapshot_of(proc: GcsProcess, now: float) -> StationSnapshot:
    """The process's parts at ``now``, frozen into one snapshot."""
    link, e, intake = proc.link, proc.handover.engagement, proc.intake
    return StationSnapshot(
        t_s=now, target_system=proc.ep.target_system, vehicle=intake.vehicle, latest=proc.station.latest,
        latest_synced=intake.latest_synced, speed_mps=intake.speed_mps, phase=e.phase.name, engaged=e.engaged,
        tick=proc.last_tick, n_yc_g=proc.last_n_yc, link=link.estimate, loss=link.judged_loss(now),
        last_arrival_s=link.last_arrival_s, flowing=link.flowing(now), clock=proc.ep.sync.best(now),
        suspect=link.suspect, failsafe=link.failsafe, limits_known=proc.handover.ready(),
        alerts=proc.health.alerts(), age_bound_s=proc.age_bound_s)


def watch(proc: GcsProcess, now_s: float) -> None:
    """Each control tick, engaged or not: the link checked, the station's health said."""
    proc.link.assess(now_s, proc.ep.sync)
    ad = proc.handover.adapter
    if ad is not None and ad.pitch_taken_now():  # the roll-out is over: the reference starts here
        words, _ = take_over(proc, now_s)
        proc.event(f"wings level: taking pitch; {words}", "INFO")
    latest = proc.station.latest
    age = now_s - latest.t_meas_s if latest is not None else math.inf
    stale = latest is not None and not age <= proc.age_bound_s
    for text, level, key in proc.health.update(now_s, proc.handover.engagement.engaged, proc.link.failsafe,
                                               stale, proc.link.suspect, age, proc.age_bound_s):
        proc.event(text, level, key)


def take_over(proc: GcsProcess, now_s: float) -> tuple[str, bool]:
    """The reference and the pilot's command start where the vehicle is found (a bumpless
    take-over); the words saying so, and whether it was in its own failsafe."""
    gamma, words, in_failsafe = found(proc.station.latest, proc.intake.vehicle, now_s)
    proc.station.take_over(gamma)
    proc.seat.take_over(gamma, now_s)
    return words, in_failsafe


def record_tick(proc: GcsProcess, t_in: float, now: float, tau: float, tick: StationTick, n_yc: float) -> None:
    """What a control tick leaves behind, after the command is out: the station's timing, the
    flight record, the last tick, the display's series. ``t_in``: the tick's start on the process
    clock; ``now``: its station time on the grid."""
    t_out = proc.clock()
    rec = proc.record
    rec.compute_s.append(t_out - t_in)
    latest = proc.station.latest
    if latest is not None and latest.t_arrival_s != proc._used_arrival:  # first use of this sample
        proc._used_arrival = latest.t_arrival_s
        rec.sample_to_command_s.append(t_out - proc.t0 - latest.t_arrival_s)
    rec.tick(tau, now, tick.theta_ref_rad, n_yc, tick.lambda_hat, tick.s)
    proc.last_tick, proc.last_n_yc = tick, n_yc
    proc.outputs.scalars(now, tick_scalars(tick, n_yc, proc.link.estimate, proc.link.loss(now)))


def check_failsafe(proc: GcsProcess, now: float) -> None:
    """The telemetry failsafe entered: said, with what the station does about it."""
    if not proc.link.check_silence(now):
        return
    timeout = proc.cfg.station.failsafe_timeout_s
    if proc.handover.adapter.holds_on_silence:
        proc.event(f"failsafe: telemetry silent for > {timeout} s, commanding 1 g level", "ERROR")
    else:
        proc.event(f"failsafe: telemetry silent for > {timeout} s, stopped streaming "
                   f"commands: the autopilot's own timeout and failsafe take over", "ERROR")


async def stop_when_done(proc: GcsProcess, after_engaged_s: float, engage_timeout_s: float) -> None:
    """Stop ``after_engaged_s`` after engagement, or when engagement never came."""
    while not proc.stop.is_set():
        t, engaged_at = proc.now(), proc.handover.engagement.engaged_at_s
        if t > engage_timeout_s if engaged_at is None else t - engaged_at >= after_engaged_s:
            proc.stop.set()
            return
        await asyncio.sleep(0.1)
