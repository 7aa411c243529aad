"""The wrong states a run would otherwise keep silent, each said once as a warning (pure; the
process turns a notice into an event, which the console, the display and summary.json carry)."""

from __future__ import annotations

import ipaddress
import math

from rps_gcs.station import LinkEstimate

RTT_REL_TOLERANCE = 0.25  # the measured round trip may differ from the known one by this much ...
RTT_ABS_TOLERANCE_S = 0.05  # ... plus this (jitter, the vehicle's own processing)
RTT_SUSTAIN_S = 3.0  # for this long before it is said

Notice = tuple[str, str, str]  # (text, level, key)


def rtt_mismatch(known_rtt_s: float, measured_rtt_s: float) -> bool:
    """The measured round trip lies outside the known one's tolerance band."""
    return abs(measured_rtt_s - known_rtt_s) > RTT_REL_TOLERANCE * known_rtt_s + RTT_ABS_TOLERANCE_S


class RunChecks:
    """The measured round trip against the configured one; at the end, whether a vehicle was heard."""

    def __init__(self, known_uplink_s: float, known_downlink_s: float, horizon_mode: str):
        self.known_rtt_s = known_uplink_s + known_downlink_s
        self.horizon_mode = horizon_mode
        self._off_since_s: float | None = None
        self.rtt_warned = False

    def link(self, now_s: float, est: LinkEstimate) -> list[Notice]:
        if self.rtt_warned or not est.valid or not math.isfinite(est.rtt_s):
            return []
        if not rtt_mismatch(self.known_rtt_s, est.rtt_s):
            self._off_since_s = None
            return []
        if self._off_since_s is None:
            self._off_since_s = now_s
        if now_s - self._off_since_s < RTT_SUSTAIN_S:
            return []
        self.rtt_warned = True
        follows = ("the predictor follows the measured delays" if self.horizon_mode == "measured" else
                   "the predictor still uses the known horizon: the quickened display is off by the difference")
        return [(f"measured round trip {est.rtt_s:.2f} s against the configured {self.known_rtt_s:.2f} s "
                 f"(link.uplink_delay_s + link.downlink_delay_s; a relay or the emulator's own link "
                 f"adds to it); {follows}", "WARN", "rtt-mismatch")]

    @staticmethod
    def at_end(heard: bool, connection: str) -> list[Notice]:
        if heard:
            return []
        return [(f"no vehicle was ever heard on {connection}: is the vehicle sending there "
                 "(rps-emu --gcs, a relay's --forward, the autopilot's output)?", "ERROR", "no-vehicle")]


def pilot_notices(pilot_source: str, pilot_endpoint: str | None) -> list[Notice]:
    """--pilot and pilot.source must come together, or the stick is silently ignored."""
    if pilot_endpoint and pilot_source != "manual_control":
        return [(f"--pilot {pilot_endpoint} is given but pilot.source = {pilot_source!r}: the stick is ignored "
                 "(add --set pilot.source=manual_control)", "WARN", "pilot")]
    if pilot_source == "manual_control" and not pilot_endpoint:
        return [("pilot.source = 'manual_control' without --pilot udpin:HOST:PORT: no stick can arrive, the "
                 "station holds level", "WARN", "pilot")]
    return []


def _loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def signing_notices(kind: str, host: str, endpoint: str, signed: bool) -> list[Notice]:
    """Unsigned MAVLink beyond this machine: anyone who reaches the link can command the vehicle
    (the documented limit of MAVLink without signing), so the operator is told at the start."""
    if signed or (kind != "serial" and _loopback(host)):
        return []
    return [(f"flying UNSIGNED over {endpoint}: whoever can send to that link can command the vehicle and "
             "change its streams; sign it (signing.key_file or --signing-key-file, docs/real-autopilot.md)",
             "WARN", "unsigned")]
