"""The link as the station measures it: telemetry arrivals (rate, loss, silence) and the one
estimate of the uplink and downlink delays (pure; times are station seconds).

One formula for the delays: the downlink is the samples' age when they arrived (their vehicle
timestamps moved onto the station clock by TIMESYNC), the uplink is the round trip minus that
downlink. Both are medians of the recent measurements (the last ``AGE_WINDOW`` ages, the last
``RTT_WINDOW`` round trips): one sample read late by a busy station, or one slow TIMESYNC reply,
moves neither. Before the first TIMESYNC round trip, and the first sample aged with its clock
offset, the configured delays stand (``valid`` False).

The estimate is checked, not only computed (``assess``): the downlink lies within [0, RTT] (up
and down each >= 0 and adding up to the round trip) within ``SPLIT_TOLERANCE``, the round trip
within the longest the predictor may fly, no TIMESYNC offset leap was refused and no real samples
were stamped in the future lately. Otherwise the estimate is ``suspect`` (with the reason) for as
long as that lasts: the station then flies the configured delays and does not engage."""

from __future__ import annotations

import math
import statistics
from collections import deque

import numpy as np

from rps_gcs.metrics import Ring
from rps_gcs.station import LinkEstimate


AGE_WINDOW = 25  # a quarter to half a second of samples at the usual 50-100 Hz
RTT_WINDOW = 5  # TIMESYNC round trips (about 5 s at 1 Hz)
# the downlink may exceed the round trip, or fall below zero, by this much before the split is
# called inconsistent: the medians of two different streams (telemetry ages, TIMESYNC round trips)
# differ by the vehicle's own send latency and by jitter, tens of ms on every link measured here
SPLIT_TOLERANCE_S, SPLIT_TOLERANCE_REL = 0.05, 0.25
RECENT_S = 2.0  # a refused offset leap or future-stamped samples keep the estimate suspect this long
FUTURE_SUSPECT_COUNT = 3  # future-stamped samples within RECENT_S that make it suspect
INTERVAL_WINDOW = 25  # sample intervals behind typical_interval_s
# telemetry loss is counted over the last LOSS_WINDOW_S [s], or over as long as it takes to expect
# LOSS_MIN_EXPECTED samples at the requested rate (at 4 Hz one lost sample of 4 would read 25 %),
# and is judged only once that whole window lies after the first sample (a window holding only
# the first few samples counts the time before them as lost: issue 31)
LOSS_WINDOW_S = 1.0
LOSS_MIN_EXPECTED = 20
SPREAD_SAMPLES = 7200  # the estimate once a second: two hours for the summary's spread


class ArrivalWindow:
    """Arrival times of the last ``window_s`` of telemetry samples (the clock is monotonic, so
    the deque stays sorted and old arrivals leave from the left)."""

    def __init__(self, window_s: float = 1.0):
        self.window_s = window_s
        self._t: deque[float] = deque()

    def add(self, t_s: float) -> None:
        self._t.append(t_s)
        self._trim(t_s)

    def count(self, now_s: float, within_s: float) -> int:
        """How many arrivals lie in [now - within_s, now] (within_s <= window_s)."""
        self._trim(now_s)
        n = 0
        for a in reversed(self._t):
            if now_s - a > within_s:
                break
            n += 1
        return n

    def _trim(self, now_s: float) -> None:
        while self._t and now_s - self._t[0] > self.window_s:
            self._t.popleft()


class StreamWatch:
    """When to ask the vehicle again for its telemetry streams, sooner than the 1 Hz housekeeping:
    once the samples that were flowing have stopped for ``gap_intervals`` telemetry periods (at
    least ``min_gap_s``), then again at most once per round trip (at least ``min_retry_s``), so a
    request has time to take effect before the next one.

    On an unsigned link anyone may send the vehicle MAV_CMD_SET_MESSAGE_INTERVAL (ArduPilot, PX4
    and the emulator obey any sender, as MAVLink allows): one stranger's 10 s interval stopped the
    samples, and the station sat 1.2 s in failsafe until its housekeeping noticed (issue 28). A
    lost request or a vehicle that rebooted looks the same, and gets the same answer. Pure: time
    is passed in."""

    def __init__(self, telemetry_rate_hz: float, gap_intervals: float = 5.0, min_gap_s: float = 0.1,
                 min_retry_s: float = 0.25):
        self.gap_s = max(min_gap_s, gap_intervals / telemetry_rate_hz)
        self.gap_intervals = gap_intervals
        self.min_retry_s = min_retry_s
        self.requests = 0  # streams asked for again because the samples stopped
        self._asked_s = -math.inf

    def due(self, now_s: float, last_arrival_s: float | None, rtt_s: float | None,
            typical_interval_s: float | None = None) -> bool:
        """True when the streams should be asked for again now (and counts it). A vehicle that
        streams slower than asked (``typical_interval_s``, its samples' usual spacing) is judged
        by its own pace: asked again only after ``gap_intervals`` of those, not every round trip."""
        gap_s = self.gap_s
        if typical_interval_s is not None and math.isfinite(typical_interval_s):
            gap_s = max(gap_s, self.gap_intervals * typical_interval_s)
        if last_arrival_s is None or now_s - last_arrival_s < gap_s:
            return False
        retry_s = max(self.min_retry_s, rtt_s if rtt_s is not None and math.isfinite(rtt_s) else 0.0)
        if now_s - self._asked_s < retry_s:
            return False
        self._asked_s = now_s
        self.requests += 1
        return True


class LinkMonitor:
    """Telemetry arrivals, the telemetry failsafe and the measured link delays."""

    def __init__(self, known_uplink_s: float, known_downlink_s: float, telemetry_rate_hz: float,
                 failsafe_timeout_s: float, max_rtt_s: float = math.inf):
        self.known_uplink_s, self.known_downlink_s = known_uplink_s, known_downlink_s
        self.max_rtt_s = max_rtt_s  # the longest measured round trip the predictor may fly
        self.telemetry_rate_hz = telemetry_rate_hz
        self.failsafe_timeout_s = failsafe_timeout_s
        self.loss_window_s = max(LOSS_WINDOW_S, LOSS_MIN_EXPECTED / telemetry_rate_hz)
        self.arrivals = ArrivalWindow(self.loss_window_s)
        self.first_arrival_s: float | None = None
        self.last_arrival_s: float | None = None
        self._intervals: deque[float] = deque(maxlen=INTERVAL_WINDOW)
        self.failsafe = False
        self._rtts: deque[float] = deque(maxlen=RTT_WINDOW)
        self._ages: deque[float] = deque(maxlen=AGE_WINDOW)
        self.suspect = ""  # why the estimate is not trusted now ("" when it is); set by assess
        self._future: deque[float] = deque(maxlen=FUTURE_SUSPECT_COUNT)  # when future stamps were refused
        self._spread = {k: Ring(SPREAD_SAMPLES) for k in ("rtt_s", "uplink_s", "downlink_s")}
        self._spread_next_s = 0.0

    # ---- arrivals and the failsafe ------------------------------------------------------
    def arrived(self, now_s: float) -> bool:
        """A sample arrived (in any order: the link is alive). True when it ends a failsafe."""
        regained = self.failsafe
        self.failsafe = False
        if self.last_arrival_s is not None and now_s > self.last_arrival_s:
            self._intervals.append(now_s - self.last_arrival_s)
        self.last_arrival_s = now_s if self.last_arrival_s is None else max(now_s, self.last_arrival_s)
        if self.first_arrival_s is None:
            self.first_arrival_s = now_s
        self.arrivals.add(now_s)
        return regained

    @property
    def typical_interval_s(self) -> float | None:
        """The median of the last intervals between samples (a gap of silence does not move it)."""
        return statistics.median(self._intervals) if self._intervals else None

    def check_silence(self, now_s: float) -> bool:
        """True when telemetry has just been silent for longer than the failsafe timeout."""
        silent = self.last_arrival_s is None or now_s - self.last_arrival_s > self.failsafe_timeout_s
        entered = silent and not self.failsafe
        self.failsafe = self.failsafe or silent
        return entered

    def flowing(self, now_s: float) -> bool:
        """Telemetry comes at a quarter of the requested rate or more (counted over 0.5 s)."""
        return self.arrivals.count(now_s, 0.5) >= 0.25 * self.telemetry_rate_hz

    def slow(self, now_s: float) -> bool:
        """Telemetry comes at less than half the requested rate (counted over 1 s)."""
        return self.arrivals.count(now_s, 1.0) < 0.5 * self.telemetry_rate_hz

    def loss(self, now_s: float) -> float:
        """The fraction of the requested samples missing over the loss window (``loss_window_s``),
        however short the time since the first sample (the recording's raw series)."""
        expected = self.telemetry_rate_hz * self.loss_window_s
        return max(0.0, 1.0 - self.arrivals.count(now_s, self.loss_window_s) / expected)

    def judged_loss(self, now_s: float) -> float | None:
        """``loss``, once the whole loss window lies after the first sample; None before (what the
        console and the HUD show: no figure rather than a figure from a part-filled window)."""
        if self.first_arrival_s is None or now_s - self.first_arrival_s < self.loss_window_s:
            return None
        return self.loss(now_s)

    # ---- the delays ---------------------------------------------------------------------
    def round_trip(self, rtt_s: float) -> None:
        """A TIMESYNC round trip completed (a non-finite one is not a measurement)."""
        if math.isfinite(rtt_s):
            self._rtts.append(rtt_s)

    def sample_age(self, age_s: float) -> None:
        """A sample's age on arrival, on the synchronised clock."""
        if math.isfinite(age_s):
            self._ages.append(max(age_s, 0.0))

    def synced(self, sync, now_s: float) -> None:
        """``sync`` (a TimesyncEstimator) took a reply: its round trip counts once the clock
        offset is known."""
        if sync.best(now_s) is not None and (last := sync.latest()) is not None:
            self.round_trip(last.rtt_s)

    def stamp(self, sync, now_s: float, t_vehicle_s: float) -> float:
        """A sample's measurement time on the station clock: its vehicle stamp moved by the best
        TIMESYNC offset (every arrival's age then counts toward the downlink: the link's delay, not
        only the newest sample's, a fast one), or one known downlink before its arrival while no
        offset is known."""
        best = sync.best(now_s)
        if best is None:
            return now_s - self.known_downlink_s
        t_meas = t_vehicle_s + best.offset_s
        self.sample_age(now_s - t_meas)
        return t_meas

    def future_stamped(self, now_s: float) -> None:
        """A sample was refused as stamped in the future by the clock offset."""
        self._future.append(now_s)

    def reset(self) -> None:
        """The vehicle restarted: its clock and everything measured against it are gone."""
        self._rtts.clear()
        self._ages.clear()
        self._future.clear()
        self.suspect = ""

    def _raw(self) -> tuple[float, float] | None:
        """(round trip, downlink) as measured, unchecked; None before a round trip and a sample
        aged by its offset (a configured downlink beside a measured round trip would be a split
        nobody measured)."""
        if not self._rtts or not self._ages:
            return None
        return statistics.median(self._rtts), statistics.median(self._ages)

    def why_suspect(self, now_s: float, sync) -> str:
        """Why the measured link is not to be trusted at ``now_s`` ("" when it is; pure)."""
        last_jump = getattr(sync, "last_jump", None)
        if last_jump is not None and now_s - last_jump[0] <= RECENT_S:
            return f"TIMESYNC clock offset leapt {last_jump[1]:+.2f} s (refused; the last good offset kept)"
        if len(self._future) == FUTURE_SUSPECT_COUNT and now_s - self._future[0] <= RECENT_S:
            return "samples stamped in the future by the TIMESYNC clock offset"
        raw = self._raw()
        if raw is None:
            return ""
        rtt, down = raw
        if rtt > self.max_rtt_s:
            return f"measured round trip {rtt:.2f} s over the {self.max_rtt_s:.2f} s bound (predictor.max_horizon_s)"
        tol = SPLIT_TOLERANCE_S + SPLIT_TOLERANCE_REL * rtt
        if not -tol <= down <= rtt + tol:
            return f"downlink {down:.2f} s does not fit in the round trip {rtt:.2f} s (a forged or broken clock offset)"
        return ""

    def assess(self, now_s: float, sync) -> tuple[str, str] | None:
        """Check the estimate at ``now_s`` (every control tick); returns (was, now) when the verdict
        changed, for the caller to say. Once a second the estimate joins the summary's spread."""
        was, self.suspect = self.suspect, self.why_suspect(now_s, sync)
        est = self.estimate
        if est.valid and not self.suspect and now_s >= self._spread_next_s:
            self._spread_next_s = now_s + 1.0
            for k, ring in self._spread.items():
                ring.append(getattr(est, k))
        return (was, self.suspect) if bool(was) != bool(self.suspect) else None

    def spread(self) -> dict | None:
        """The trusted estimate's spread over the flight (once a second): p5, p50, p95, min, max, n."""
        out = {}
        for k, ring in self._spread.items():
            a = ring.values()
            if not a.size:
                return None
            p5, p50, p95 = (float(v) for v in np.percentile(a, [5, 50, 95]))
            out[k] = {"p5": p5, "p50": p50, "p95": p95, "min": float(a.min()), "max": float(a.max()), "n": int(a.size)}
        return out

    @property
    def estimate(self) -> LinkEstimate:
        raw = self._raw()
        if raw is None:
            return LinkEstimate(False, self.known_uplink_s, self.known_downlink_s, float("nan"), self.suspect)
        rtt, down = raw
        down = min(max(down, 0.0), rtt)  # inside the round trip (when it is not, ``suspect`` says so)
        return LinkEstimate(True, rtt - down, down, rtt, self.suspect)
