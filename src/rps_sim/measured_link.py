"""The station's measured link in lockstep: TIMESYNC replies and telemetry stamps, as rps-gcs
takes them (rps_gcs.session.intake), feeding the same TimesyncEstimator and LinkMonitor.

The vehicle's clock is the simulation's (the emulator's clock starts with the run), so the
TIMESYNC offset holds only its own error: half the link's asymmetry, which TIMESYNC cannot see.
The measured uplink and downlink are then each RTT/2 on an asymmetric link, while their sum
(the prediction horizon) and the telemetry age on the estimated clock stay consistent with it.
Replies and samples are handled in arrival order, each at its own arrival time, as the live
station's receive path does between control ticks.
"""

from __future__ import annotations

from rps_gcs.config.gcs import GcsStation
from rps_gcs.mavlink.timesync import TimesyncEstimator
from rps_gcs.session.link import LinkMonitor
from rps_gcs.station import LinkEstimate, Station, Telemetry
from rps_sim.links import TimesyncExchange

FAILSAFE_TIMEOUT_S = GcsStation.model_fields["failsafe_timeout_s"].default


class MeasuredIntake:
    def __init__(self, station: Station, exchange: TimesyncExchange, telemetry_rate_hz: float):
        self.station = station
        self.sync = TimesyncEstimator()
        self.link = LinkMonitor(station.uplink_s, station.downlink_s, telemetry_rate_hz, FAILSAFE_TIMEOUT_S)
        self._requests = exchange.request_t_s.tolist()
        self._req_i = 0
        self._reply_t = exchange.reply.deliver_t_s.tolist()
        self._reply_p = exchange.reply.packet.tolist()
        self._reply_i = 0
        self._reply_request = exchange.reply_request.tolist()
        self._reply_tc1 = exchange.reply_tc1_s.tolist()

    @property
    def estimate(self) -> LinkEstimate:
        return self.link.estimate

    @property
    def replies_taken(self) -> int:
        """How many TIMESYNC replies have been handled (the estimate moves only with them and samples)."""
        return self._reply_i

    def take(self, now_s: float, samples: list[tuple[float, object]]) -> None:
        """Replies due by ``now_s`` and ``samples`` ((arrival, VehicleSample), in arrival order),
        merged by arrival time (a sample before a reply at the same instant)."""
        for t_arr, s in samples:
            self._replies_until(t_arr, strictly_before=True)
            self._sample(t_arr, s)
        self._replies_until(now_s, strictly_before=False)

    def _replies_until(self, t_s: float, strictly_before: bool) -> None:
        while self._reply_i < len(self._reply_t):
            t = self._reply_t[self._reply_i]
            if t > t_s or (strictly_before and t == t_s):
                return
            j = self._reply_p[self._reply_i]
            self._reply_i += 1
            self._sent_until(t)
            ts1 = int(self._requests[self._reply_request[j]] * 1e9)
            if self.sync.on_reply(t, ts1, int(self._reply_tc1[j] * 1e9)) is not None:
                self.link.synced(self.sync, t)  # as Intake.handle

    def _sent_until(self, t_s: float) -> None:
        """The requests the station had sent by ``t_s`` (the estimator takes only replies to those)."""
        while self._req_i < len(self._requests) and self._requests[self._req_i] <= t_s:
            self.sync.on_request(int(self._requests[self._req_i] * 1e9))
            self._req_i += 1

    def _sample(self, now_s: float, s) -> None:
        """As Intake.sample: the vehicle stamp onto the station clock by the best offset."""
        t_meas = self.link.stamp(self.sync, now_s, s.t_s)
        self.link.arrived(now_s)
        self.station.ingest(Telemetry(t_meas, now_s, s.gamma_rad, s.n_y_g))
