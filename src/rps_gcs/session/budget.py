"""The link's byte budget and the telemetry rate that fits it (pure: no I/O, no clock).

A telemetry radio carries a few kB/s. On a 57 600 baud serial port a SiK-class radio moves at
most 5 760 B/s each way (8N1: ten bits on the wire per byte), and the four streams the station
flies on, at 50 Hz, are up to 9 350 B/s. A station that asks for more than its link carries fills
the radio's buffer: telemetry arrives later and later (a delay the predictor was not told about)
until the buffer drops frames (docs/serial.md measures both). So the station asks for the highest
rate of ``RATE_LADDER_HZ`` (at most the configured one) whose frames fit a share of the budget,
and says so in one line.

The budget: ``link.bandwidth_Bps`` when set, else a serial device's baud / 10, else none (UDP and
TCP: the configured rate is asked for, as before). Frame sizes are MAVLink 2's largest (10 header
bytes, the whole payload, 2 CRC bytes, 13 more when signed): MAVLink 2 trims trailing zero bytes,
so the real frames are at most this.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from pymavlink.dialects.v20 import common as mavlink

FRAME_OVERHEAD_BYTES = 12  # MAVLink 2: 10 header bytes + 2 CRC bytes
SIGNATURE_BYTES = 13  # link id, 6-byte timestamp, 6-byte signature
SERIAL_BITS_PER_BYTE = 10  # 8N1: a start bit, eight data bits, a stop bit
# the rates the station picks from below the configured one: whole divisions of the usual 50 Hz
# control rate first, so the samples land on the same control ticks every period
RATE_LADDER_HZ = (200.0, 100.0, 50.0, 40.0, 25.0, 20.0, 10.0, 5.0, 2.0, 1.0)
# what every adapter sends each control tick (rps_gcs.adapters: the command and n_yc by name)
COMMAND_IDS = (mavlink.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET, mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT)


def frame_bytes(msg_id: int, signed: bool = False) -> int:
    """The largest MAVLink 2 frame of message ``msg_id`` on the wire [bytes]."""
    payload = mavlink.mavlink_map[msg_id].unpacker.size
    return FRAME_OVERHEAD_BYTES + payload + (SIGNATURE_BYTES if signed else 0)


def frames_bytes(msg_ids, signed: bool = False) -> int:
    """One frame of each of ``msg_ids`` [bytes]."""
    return sum(frame_bytes(m, signed) for m in msg_ids)


@dataclass(frozen=True)
class LinkBudget:
    bytes_per_s: float | None  # each way; None: not known (the configured rate is asked for)
    source: str  # where it came from, for the console line


def link_budget(kind: str, baud: int, configured_Bps: float | None) -> LinkBudget:
    """The link's bytes/s each way: ``configured_Bps`` (link.bandwidth_Bps) when set, else a serial
    device's ``baud`` / 10, else unknown. ``kind``/``baud``: rps_gcs.connection.Endpoint's."""
    if configured_Bps is not None:
        return LinkBudget(float(configured_Bps), "link.bandwidth_Bps")
    if kind == "serial":
        return LinkBudget(baud / SERIAL_BITS_PER_BYTE, f"serial {baud} baud, 8N1")
    return LinkBudget(None, f"{kind}: no link.bandwidth_Bps")


@dataclass(frozen=True)
class RatePlan:
    """The telemetry rate asked of the vehicle, and the bytes/s it and the commands use."""

    asked_hz: float  # station.telemetry_rate_hz, as configured
    rate_hz: float  # what the station asks for
    budget_Bps: float | None
    source: str
    share: float  # of the budget the telemetry streams may use (link.telemetry_share)
    set_bytes: int  # one frame of each telemetry stream
    telemetry_Bps: float  # set_bytes * rate_hz
    uplink_Bps: float  # the commands at the control rate, the heartbeat and TIMESYNC requests
    streams: int

    @property
    def fits(self) -> bool:
        return self.budget_Bps is None or self.telemetry_Bps <= self.share * self.budget_Bps + 1e-9

    @property
    def uplink_fits(self) -> bool:
        return self.budget_Bps is None or self.uplink_Bps <= self.share * self.budget_Bps + 1e-9

    def notices(self) -> list[tuple[str, str, str]]:
        """What the console says: nothing without a budget, one line with one, a warning for a
        direction that does not fit even so."""
        if self.budget_Bps is None:
            return []
        cap = self.share * self.budget_Bps
        lowered = "" if self.rate_hz == self.asked_hz else \
            f" (station.telemetry_rate_hz {self.asked_hz:g} Hz would be {self.set_bytes * self.asked_hz:.0f} B/s)"
        out = [(f"link budget {self.budget_Bps:.0f} B/s each way ({self.source}): telemetry {self.streams} streams "
                f"at {self.rate_hz:g} Hz = {self.telemetry_Bps:.0f} B/s of {cap:.0f} B/s "
                f"({self.share:.0%}){lowered}; uplink {self.uplink_Bps:.0f} B/s", "INFO", "link-budget")]
        if not self.fits:
            out.append((f"link budget: even {self.rate_hz:g} Hz telemetry ({self.telemetry_Bps:.0f} B/s) is over "
                        f"{cap:.0f} B/s: the radio's buffer will fill (late, then lost telemetry)", "WARN",
                        "link-budget-telemetry"))
        if not self.uplink_fits:
            out.append((f"link budget: the uplink needs {self.uplink_Bps:.0f} B/s, over {cap:.0f} B/s: commands "
                        f"will queue in the radio (lower station.control_rate_hz)", "WARN", "link-budget-uplink"))
        return out

    def as_dict(self) -> dict:
        return {**asdict(self), "fits": self.fits, "uplink_fits": self.uplink_fits}


def fitting_rate_hz(asked_hz: float, set_bytes: int, cap_Bps: float) -> float:
    """The highest of ``asked_hz`` and the ladder's rates below it whose ``set_bytes`` frames fit
    ``cap_Bps``; the ladder's lowest when none does."""
    for rate in (asked_hz, *(r for r in RATE_LADDER_HZ if r < asked_hz)):
        if set_bytes * rate <= cap_Bps + 1e-9:
            return rate
    return min(asked_hz, RATE_LADDER_HZ[-1])


def plan_rates(asked_hz: float, wanted: tuple[tuple[int, ...], ...], budget: LinkBudget, share: float,
               control_rate_hz: float, heartbeat_hz: float, timesync_hz: float, signed: bool = False) -> RatePlan:
    """The telemetry rate for ``wanted`` (each adapter's stream ids the vehicle may be asked for:
    the largest set counts, the adapter being chosen only once the vehicle is heard)."""
    set_bytes = max(frames_bytes(ids, signed) for ids in wanted)
    streams = max(len(ids) for ids in wanted)
    rate = asked_hz if budget.bytes_per_s is None else fitting_rate_hz(asked_hz, set_bytes,
                                                                      share * budget.bytes_per_s)
    uplink = (control_rate_hz * frames_bytes(COMMAND_IDS, signed)
              + heartbeat_hz * frame_bytes(mavlink.MAVLINK_MSG_ID_HEARTBEAT, signed)
              + timesync_hz * frame_bytes(mavlink.MAVLINK_MSG_ID_TIMESYNC, signed))
    return RatePlan(asked_hz, rate, budget.bytes_per_s, budget.source, share, set_bytes, set_bytes * rate,
                    uplink, streams)


def end_notices(plan: RatePlan, rx_Bps: float, samples_per_s: float, measured_downlink_s: float | None,
                known_downlink_s: float) -> list[tuple[str, str, str]]:
    """At the end of a run over a link with a budget: what it carried, and the downlink delay the
    station measured against the configured one (a radio whose buffer fills adds to it)."""
    if plan.budget_Bps is None:
        return []
    down = "not measured" if measured_downlink_s is None else \
        f"{measured_downlink_s:.3f} s (link.downlink_delay_s {known_downlink_s:.3f} s)"
    return [(f"link budget: received {rx_Bps:.0f} B/s of {plan.budget_Bps:.0f} B/s, {samples_per_s:.1f} samples/s "
             f"(asked {plan.rate_hz:g} Hz, the first second at the autopilot's defaults); measured downlink {down}",
             "INFO", "link-budget-end")]
