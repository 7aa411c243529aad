"""What a flight leaves for its summary (pure, bounded): the metrics window of control ticks and
telemetry samples, the counts, the pitch the adapter commanded, and the station's timing."""

from __future__ import annotations

from collections import deque

import numpy as np

from rps_gcs.metrics import LAST_WINDOW_S, Ring, classify, lateness_ms, tracking_metrics

TIMING_SAMPLES = 20_000
# the status precedence (rps_gcs.metrics): the flight's status is its worst window's
SEVERITY = {"settled": 0, "no telemetry": 1, "limit_cycle": 2, "diverged": 3, "nan": 4}
WINDOW_LAG_S = 3.0  # a window is judged this long after it ends: its samples arrive a downlink late


def percentiles(values: Ring) -> dict | None:
    if not len(values):
        return None
    a = values.values()
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max()),
            "n": int(a.size)}


class FlightWindows:
    """The flight after the profile's metrics window, judged in windows of ``LAST_WINDOW_S`` the
    way the profile's end is (rps_gcs.metrics.classify), so that a flight that went wrong after
    the profile does not read as the profile did. Bounded: a window's ticks and samples only."""

    def __init__(self, start_tau_s: float, window_s: float = LAST_WINDOW_S):
        self.window_s = window_s
        self.next_start_s = start_tau_s
        self._ticks: deque = deque()  # (tau, theta_ref, n_yc)
        self._samples: deque = deque()  # (tau of measurement, gamma)
        self.count = {k: 0 for k in SEVERITY}
        self.worst: dict | None = None

    def tick(self, tau_s: float, theta_ref_rad: float, n_yc_g: float) -> None:
        if tau_s >= self.next_start_s:
            self._ticks.append((tau_s, theta_ref_rad, n_yc_g))
        while self._ticks and tau_s >= self.next_start_s + self.window_s + WINDOW_LAG_S:
            self._judge()

    def sample(self, tau_meas_s: float, gamma_rad: float) -> None:
        if tau_meas_s >= self.next_start_s:
            self._samples.append((tau_meas_s, gamma_rad))

    def finish(self) -> None:
        """Judge what is left, when at least half a window of it was flown."""
        if self._ticks and self._ticks[-1][0] - self.next_start_s >= 0.5 * self.window_s:
            self._judge()

    def _judge(self) -> None:
        a, b = self.next_start_s, self.next_start_s + self.window_s
        ticks = [t for t in self._ticks if t[0] < b]
        samples = [s for s in self._samples if s[0] < b + 0.5]
        while self._ticks and self._ticks[0][0] < b:
            self._ticks.popleft()
        while self._samples and self._samples[0][0] < b - 0.5:
            self._samples.popleft()
        self.next_start_s = b
        if not ticks:
            return
        status, err_max, p2p = "no telemetry", None, None
        if len(samples) >= 10 and len(ticks) >= 10:
            tk, sm = np.array(ticks), np.array(sorted(samples))
            keep = (tk[:, 0] >= sm[0, 0]) & (tk[:, 0] <= sm[-1, 0])
            if keep.sum() >= 10:
                err = tk[keep, 1] - np.interp(tk[keep, 0], sm[:, 0], sm[:, 1])
                status = classify(tk[keep, 0], err, tk[keep, 2], None)
                err_max = float(np.max(np.abs(err))) if np.all(np.isfinite(err)) else None
                p2p = float(np.ptp(tk[keep, 2])) if np.all(np.isfinite(tk[keep, 2])) else None
        self.count[status] += 1
        if self.worst is None or SEVERITY[status] > SEVERITY[self.worst["status"]]:
            self.worst = {"status": status, "t_start_s": a, "max_abs_error_rad": err_max, "n_yc_peak_to_peak_g": p2p}

    def as_dict(self) -> dict:
        return {"window_s": self.window_s, "count": dict(self.count), "worst": self.worst}


class FlightRecord:
    def __init__(self, control_rate_hz: float, telemetry_rate_hz: float, profile_duration_s: float):
        self.profile_duration_s = profile_duration_s
        # the metrics window (the profile and a margin), not the session: a long flight stays flat
        window_s = profile_duration_s + 60.0
        self.ticks: deque = deque(maxlen=int(window_s * control_rate_hz))
        self.samples: deque = deque(maxlen=int(window_s * telemetry_rate_hz))
        self.tick_count = 0
        self.sample_count = 0
        self._pitch = [float("inf"), float("-inf"), 0]  # min, max, n of the commanded pitch
        self.compute_s = Ring(TIMING_SAMPLES)  # tick start -> command handed to the socket
        self.jitter_s = Ring(TIMING_SAMPLES)  # control tick start - its deadline
        self.sample_to_command_s = Ring(TIMING_SAMPLES)  # telemetry datagram in -> command out
        self.overruns = 0  # control ticks that started after the next one was due
        self.windows = FlightWindows(profile_duration_s)  # the flight after the profile
        self.read_late_s = Ring(TIMING_SAMPLES)  # datagram in the kernel -> read by the station

    def in_window(self, tau_s: float | None) -> bool:
        """``tau_s``: time since engagement, None before it."""
        return tau_s is None or tau_s <= self.profile_duration_s + 10.0

    def sample(self, tau_s: float | None, t_meas_s: float, gamma_rad: float, n_y_g: float,
               engaged_at_s: float | None = None) -> None:
        self.sample_count += 1
        if self.in_window(tau_s):
            self.samples.append((t_meas_s, gamma_rad, n_y_g))
        if engaged_at_s is not None:
            self.windows.sample(t_meas_s - engaged_at_s, gamma_rad)

    def tick(self, tau_s: float, now_s: float, theta_ref_rad: float, n_yc_g: float, lambda_hat: float,
             s: float) -> None:
        self.tick_count += 1
        if self.in_window(tau_s):
            self.ticks.append((tau_s, now_s, theta_ref_rad, n_yc_g, lambda_hat, s))
        self.windows.tick(tau_s, theta_ref_rad, n_yc_g)

    def commanded_pitch(self, theta_rad: float) -> None:
        p = self._pitch
        p[0], p[1], p[2] = min(p[0], theta_rad), max(p[1], theta_rad), p[2] + 1

    def pitch_summary(self) -> dict | None:
        lo, hi, n = self._pitch
        return {"min": lo, "max": hi, "n": n} if n else None

    def timing(self) -> dict:
        return {"tick_compute_s": percentiles(self.compute_s), "tick_jitter_s": percentiles(self.jitter_s),
                "sample_to_command_s": percentiles(self.sample_to_command_s),
                "datagram_read_late_s": percentiles(self.read_late_s),
                # the jitter again, in the shape rps-emu and rps-netem report their lateness in
                "tick_late_ms": lateness_ms(self.jitter_s.values())}

    def tracking(self, engaged_at_s: float | None) -> dict:
        """The tracking metrics over the profile, the telemetry interpolated onto the ticks."""
        if engaged_at_s is None or len(self.ticks) < 10 or len(self.samples) < 10:
            return {"status": None}
        tk, sm = np.array(self.ticks), np.array(self.samples)
        t_tel = sm[:, 0] - engaged_at_s
        tau = tk[:, 0]
        keep = (tau <= self.profile_duration_s) & (tau <= t_tel.max()) & (tau >= t_tel.min())
        if keep.sum() < 10:
            return {"status": None}
        order = np.argsort(t_tel)
        theta = np.interp(tau[keep], t_tel[order], sm[order, 1])
        m = tracking_metrics(tau[keep], tk[keep, 2], theta, tk[keep, 3])
        m["metrics_window_s"] = float(tau[keep][-1])
        return m

    def whole_flight(self, engaged_at_s: float | None) -> dict:
        """summary.json's status over the whole flight: the profile's (``status_profile``) and
        every window after it (``flight_windows``); ``status`` is the worst of them."""
        m = self.tracking(engaged_at_s)
        self.windows.finish()
        statuses = [m["status"]] if m["status"] is not None else []
        statuses += [k for k, n in self.windows.count.items() if n and k != "no telemetry"]
        worst = max(statuses, key=SEVERITY.__getitem__) if statuses else None
        return {**m, "status": worst, "status_profile": m["status"], "flight_windows": self.windows.as_dict()}
