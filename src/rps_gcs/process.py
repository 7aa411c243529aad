"""rps-gcs: the ground-station process. A thin asyncio shell around the pure cores.

The shell owns the clock, the socket, the files and the display; the decisions are made by
``GcsEndpoint`` (MAVLink), ``Station`` (prediction and control) and ``Assembler`` (telemetry).
"""

from __future__ import annotations

import asyncio
import json
import math
import signal
import socket
import time
from collections import deque
from dataclasses import asdict
from pathlib import Path

import numpy as np

from rps_gcs.config.gcs import GcsFile
from rps_gcs.connection import Endpoint
from rps_gcs.display.rerun_display import DEG, Display
from rps_gcs.mavlink.endpoint import (Assembler, CommandAck, GcsEndpoint, Kinematics, Load, StatusText, Synced,
                                      VehicleHeartbeat)
from rps_gcs.metrics import tracking_metrics
from rps_gcs.pilot.manual import ManualControlInput
from rps_gcs.pilot.reference import raw_command
from rps_gcs.station import LinkEstimate, Station, Telemetry

RESTART_JUMP_S = 1.0


def _pcts(values) -> dict | None:
    if not values:
        return None
    a = np.asarray(values)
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
                 clock=time.monotonic, pilot_endpoint: Endpoint | None = None):
        self.cfg = cfg
        self.conn = endpoint
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.clock = clock
        st = cfg.station
        self.ep = GcsEndpoint(st.sysid, st.compid, st.target_system or None)
        self.station = Station(cfg.controller, cfg.predictor, cfg.reference, st.control_rate_hz,
                               cfg.link.uplink_delay_s, cfg.link.downlink_delay_s)
        self.asm = Assembler()
        from rps_gcs.tlog import TlogWriter

        self.tlog = TlogWriter(self.out / "gcs.tlog")
        d = cfg.display
        self.display = Display(self.out / "run.rrd", application_id="rps-gcs", viewer=viewer or d.viewer,
                               memory_limit=d.memory_limit, web_port=d.web_port, grpc_port=d.grpc_port)
        self.t0 = clock()
        self.peer: tuple[str, int] | None = None
        self.transport = None
        self.engaged_at: float | None = None
        self.last_arrival: float | None = None
        self.last_vehicle_t: float | None = None
        self.failsafe = False
        self.events: list[dict] = []
        self.ticks: deque = deque(maxlen=int(3600 * st.control_rate_hz))
        self.samples: deque = deque(maxlen=int(3600 * st.telemetry_rate_hz))
        self.arrivals: deque = deque(maxlen=1000)
        self.pilot_endpoint = pilot_endpoint
        self.manual = ManualControlInput(cfg.pilot.stick_full_scale_rad)
        self.stop = asyncio.Event()
        self.errors = 0
        self.tick_lateness_s: list[float] = []
        self.latency_s: deque = deque(maxlen=100_000)  # tick start -> command handed to the socket
        self.tick_jitter_s: deque = deque(maxlen=100_000)  # control tick start - its deadline
        self.sample_to_command_s: deque = deque(maxlen=100_000)  # telemetry datagram in -> command out
        self._used_arrival: float | None = None
        self.estimate = LinkEstimate(False, cfg.link.uplink_delay_s, cfg.link.downlink_delay_s, float("nan"))

    # ---- helpers ----------------------------------------------------------------------
    def now(self) -> float:
        return self.clock() - self.t0

    def event(self, text: str, level: str = "INFO") -> None:
        t = self.now()
        self.events.append({"t_s": round(t, 4), "level": level, "text": text})
        self.display.log_event(t, text, level)
        print(f"[rps-gcs {t:8.3f}] {level}: {text}", flush=True)

    def _send(self) -> None:
        frames = self.ep.take_frames()
        if not frames:
            return
        self.tlog.write(time.time(), frames)
        if self.transport is None:
            return
        dest = self.peer if self.conn.kind == "udpin" else (self.conn.host, self.conn.port)
        if dest is None:
            return  # udpin: nobody to talk to until the vehicle speaks
        for fr in frames:
            self.transport.sendto(fr, dest)

    # ---- receive ----------------------------------------------------------------------
    def on_datagram(self, data: bytes, addr) -> None:
        now = self.now()
        if self.conn.kind == "udpin":
            self.peer = addr
        events = self.ep.receive(now, data)
        if self.ep.rx_raw:
            self.tlog.write(time.time(), self.ep.rx_raw)
            self.ep.rx_raw = []
        for ev in events:
            self.handle(now, ev)
        self._send()  # timesync answers

    def handle(self, now: float, ev) -> None:
        if isinstance(ev, (Kinematics, Load)):
            if self.last_vehicle_t is not None and ev.t_vehicle_s < self.last_vehicle_t - RESTART_JUMP_S:
                self.event(f"vehicle clock went back {self.last_vehicle_t:.1f} s -> {ev.t_vehicle_s:.1f} s: "
                           "vehicle restarted", "WARN")
                self.station.latest = None
                self.ep.sync = type(self.ep.sync)()
                self.asm = Assembler()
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
            if self.ep.counters.by_type.get("HEARTBEAT", 0) == 1:
                self.event(f"vehicle sysid {ev.sysid} (autopilot {ev.autopilot}) heard; requesting telemetry")
                self.ep.request_intervals(self.cfg.station.telemetry_rate_hz)
        elif isinstance(ev, CommandAck):
            pass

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
        if not self.station.ingest(Telemetry(t_meas, now, gamma, n_y)):
            return  # duplicate or older than what we have: recognised by its timestamp
        self.speed_mps = speed
        if self.last_arrival is not None and self.failsafe:
            self.failsafe = False
            self.event("telemetry regained: normal control resumes")
        self.last_arrival = now
        self.arrivals.append(now)
        self.samples.append((t_meas, gamma, n_y))
        if best is not None:
            age = now - t_meas
            self.estimate = LinkEstimate(True, max(self.estimate.rtt_s - age, 0.0)
                                         if math.isfinite(self.estimate.rtt_s) else self.estimate.uplink_s,
                                         age, self.estimate.rtt_s)
        self.display.log_scalars(now, {"fpa/delayed": gamma * DEG, "ny/delayed": n_y - 1.0})

    # ---- control ----------------------------------------------------------------------
    def control_tick(self) -> None:
        t_in = self.clock()
        now = self.now()
        st = self.cfg.station
        if self.engaged_at is None:
            # engage once telemetry flows at the requested rate (half of it within 0.5 s)
            if self.station.latest is None or sum(1 for a in self.arrivals if now - a <= 0.5) < \
                    0.25 * st.telemetry_rate_hz:
                return
            if self.cfg.predictor.horizon == "measured" and not self.estimate.valid:
                return
            self.engaged_at = now
            self.event(f"engaged: {self.cfg.controller.kind} / {self.cfg.predictor.kind} "
                       f"({self.cfg.predictor.horizon} horizon) at {st.control_rate_hz:g} Hz")
        silent = self.last_arrival is None or now - self.last_arrival > st.failsafe_timeout_s
        if silent and not self.failsafe:
            self.failsafe = True
            self.event(f"failsafe: telemetry silent for > {st.failsafe_timeout_s} s, commanding 1 g level",
                       "ERROR")
        tau = now - self.engaged_at
        if self.cfg.pilot.source == "manual_control":
            raw = self.manual.theta_c_rad or 0.0  # no stick yet: hold level
        else:
            raw = raw_command(self.cfg.reference.profile, min(tau, st.profile_duration_s))
        tick = self.station.tick(now, raw, self.estimate, hold=self.failsafe)
        speed = getattr(self, "speed_mps", self.cfg.predictor.V_mps)
        n_yc = 1.0 + tick.u_g
        self.ep.command_n_yc(now, n_yc, speed, tick.theta_pred_rad)
        self._send()
        t_out = self.clock()
        self.latency_s.append(t_out - t_in)
        latest = self.station.latest
        if latest is not None and latest.t_arrival_s != self._used_arrival:  # first use of this sample
            self._used_arrival = latest.t_arrival_s
            self.sample_to_command_s.append(t_out - self.t0 - latest.t_arrival_s)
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
    async def _every(self, period_s: float, fn, lateness: deque | None = None) -> None:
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
        self.ep.heartbeat()
        if self.ep.target_system is not None and self.last_arrival is None:
            self.ep.request_intervals(self.cfg.station.telemetry_rate_hz)
        self._send()

    def _timesync(self) -> None:
        if self.ep.target_system is not None:
            self.ep.timesync_request(self.now())
            self._send()

    async def run(self, duration_s: float | None = None) -> dict:
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                loop.add_signal_handler(sig, self.stop.set)
            except (NotImplementedError, RuntimeError):
                pass
        if self.conn.kind == "udpin":
            transport, _ = await loop.create_datagram_endpoint(lambda: _Udp(self.on_datagram),
                                                               local_addr=(self.conn.host, self.conn.port))
        elif self.conn.kind == "udpout":
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind(("127.0.0.1" if self.conn.host.startswith("127.") else "0.0.0.0", 0))
            transport, _ = await loop.create_datagram_endpoint(lambda: _Udp(self.on_datagram), sock=sock)
        else:
            raise ValueError(f"rps-gcs does not speak {self.conn.kind} yet")
        self.transport = transport
        pilot_transport = None
        if self.pilot_endpoint is not None:
            pe = self.pilot_endpoint
            pilot_transport, _ = await loop.create_datagram_endpoint(
                lambda: _Udp(lambda data, addr: self.manual.receive(self.now(), data)), local_addr=(pe.host, pe.port))
            self.event(f"pilot stick: MANUAL_CONTROL on udpin:{pe.host}:{pe.port}")
        self.event(f"listening on {self.conn.kind}:{self.conn.host}:{self.conn.port}; writing {self.out}")
        st = self.cfg.station
        tasks = [asyncio.create_task(self._every(1.0 / st.control_rate_hz, self.control_tick, self.tick_jitter_s)),
                 asyncio.create_task(self._every(1.0 / st.heartbeat_hz, self._housekeeping)),
                 asyncio.create_task(self._every(1.0 / st.timesync_hz, self._timesync)),
                 asyncio.create_task(self._every(1.0, self.display.flush))]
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
            transport.close()
            if pilot_transport is not None:
                pilot_transport.close()
            summary = self.summary()
            (self.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
            self.tlog.close()
            self.display.close()
        return summary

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
            "engaged_at_s": self.engaged_at, "ticks": len(self.ticks), "telemetry_samples": len(self.samples),
            "events": self.events,
            "counters": asdict(self.ep.counters),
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
