"""summary.json: what one rps-gcs run says about itself (configuration, link, vehicle, counters,
timing, tracking). Read at the end of the run (and by tests) from the final snapshot (what the
station knew last: the link, the clock offset, the vehicle's mode) and from the parts that
count over the whole run (``RunParts``), named and typed here, not reached through the process."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from rps_gcs.config.gcs import GcsFile
from rps_gcs.mavlink.endpoint import GcsEndpoint
from rps_gcs.realtime import RealtimeMode
from rps_gcs.session.budget import RatePlan
from rps_gcs.session.handover import Handover
from rps_gcs.session.health import Health
from rps_gcs.session.intake import IntakeCounts
from rps_gcs.session.link import LinkMonitor
from rps_gcs.session.pilot_seat import PilotSeat
from rps_gcs.session.record import FlightRecord
from rps_gcs.session.snapshot import StationSnapshot
from rps_gcs.shell.outputs import Outputs
from rps_gcs.shell.transport import Transport
from rps_gcs.station import Station


@dataclass(frozen=True)
class RunParts:
    """The parts whose counts and records the summary reports."""

    cfg: GcsFile
    station: Station
    ep: GcsEndpoint
    link: LinkMonitor
    transport: Transport
    handover: Handover
    seat: PilotSeat
    record: FlightRecord
    received: IntakeCounts  # samples received but not flown
    health: Health
    outputs: Outputs
    stream_rerequests: int  # streams asked for again (rps_gcs.session.link.StreamWatch)
    internal_errors: int  # caught by the loops, the transport's included
    realtime: RealtimeMode | None  # None: not asked for
    age_bound_s: float
    rate_plan: RatePlan  # the telemetry rate chosen for the link's budget (rps_gcs.session.budget)


def _configuration(cfg: GcsFile, station: Station) -> dict:
    p = station.predictor
    return {
        "controller": cfg.controller.kind, "predictor": cfg.predictor.kind,
        "predictor_horizon_mode": cfg.predictor.horizon,
        "uplink_delay_s": cfg.link.uplink_delay_s, "downlink_delay_s": cfg.link.downlink_delay_s,
        "predictor_horizon_s": p.horizon_s, "control_rate_hz": cfg.station.control_rate_hz,
        "Phi": p.Phi.tolist(), "Theta": p.Theta.tolist(),
        "reference": cfg.reference.model_dump(), "profile_duration_s": cfg.station.profile_duration_s,
        "station_model": {"V_mps": cfg.predictor.V_mps, "T_bar_s": cfg.predictor.T_bar_s,
                          "vehicle_delay_s": cfg.predictor.vehicle_delay_s,
                          "spasm": cfg.controller.spasm.model_dump()},
    }


def _link(final: StationSnapshot, run: RunParts) -> dict:
    best, est, ep = final.clock, final.link, run.ep
    return {
        "measured_rtt_s": best.rtt_s if best else None,
        "measured_uplink_s": est.uplink_s if est.valid else None,
        "measured_downlink_s": est.downlink_s if est.valid else None,
        "clock_offset_s": best.offset_s if best else None,
        "suspect_at_end": final.suspect or None,
        "spread": run.link.spread(),  # the trusted estimate once a second over the flight
        "clock_offset_leaps_refused": ep.sync.jumps_refused,
        "max_horizon_s": run.cfg.predictor.max_horizon_s,
        "peer_changes_refused": run.transport.peer_changes_refused,
        "full_reads": run.transport.full_reads,  # full 64-datagram reads: a backlog or a flood
        "counters": asdict(ep.counters),
        "signing": ({"enabled": True, **ep.signing_counters.as_dict()} if ep.signing_key
                    else {"enabled": False}),
    }


def _link_budget(final: StationSnapshot, run: RunParts) -> dict:
    """The plan, and what the link carried: bytes/s received, samples/s, bytes the port refused."""
    t_s = max(final.t_s, 1e-9)
    return {**run.rate_plan.as_dict(), "rx_Bps": run.ep.counters.rx_bytes / t_s,
            "samples_per_s": run.record.sample_count / t_s,
            "tx_bytes_dropped": run.transport.tx_bytes_dropped}


def _autopilot(final: StationSnapshot, run: RunParts) -> dict:
    ho = run.handover
    ad = ho.adapter
    return {
        "adapter": ad.name if ad else None,
        "adapter_clamped": ad.clamped if ad else None,
        "adapter_rejected_non_finite": ad.rejected_nonfinite if ad else None,
        "stall_protections": ad.protections if ad else None,
        "autopilot_params": dict(ho.params.values),
        "speed_hold": ad.speed_hold.p.model_dump() if ad and ad.speed_hold is not None else None,
        "aborted": ho.engagement.aborted,
        "engaged_at_s": ho.engagement.engaged_at_s,
        "found_gamma_rad": run.seat.found_rad if final.engaged else None,  # the reference's start
        "found_at_s": run.seat.found_at_s,  # engagement, or the adapter taking pitch after a roll-out
        "commanded_pitch_rad": run.record.pitch_summary(),
        "mode": {**ho.engagement.as_dict(), "last_seen": final.vehicle.custom_mode},
    }


def flight_summary(final: StationSnapshot, run: RunParts) -> dict:
    rec, out, station = run.record, run.outputs, run.station
    summary = {
        **_configuration(run.cfg, station), **_link(final, run), **_autopilot(final, run),
        "lambda_hat_final": station.spasm.lambda_hat if station.spasm else None,
        "unix_at_zero_s": run.ep.unix_at_zero_s,  # the wall clock at station time 0 (events' t_s)
        "ticks": rec.tick_count, "telemetry_samples": rec.sample_count, "stale_samples": run.received.stale_samples,
        "non_finite_ticks": station.non_finite_ticks,
        "sample_age_bound_s": run.age_bound_s,
        "samples_over_age": run.received.samples_over_age, "backlog_dropped": run.received.backlog_dropped,
        "stream_rerequests": run.stream_rerequests, "link_budget": _link_budget(final, run),
        "stale_ticks": station.stale_ticks,
        "health": run.health.as_dict(),
        "events": out.events, "events_coalesced": out.event_log.coalesced, "events_dropped": out.event_log.dropped,
        "output_errors": dict(out.errors), "tlog_frames_dropped": out.tlog.dropped,
        "control_tick_overruns": rec.overruns,
        "internal_errors": run.internal_errors,
        "manual_control_received": run.seat.manual.received,
        "timing": rec.timing(),
        "realtime": run.realtime.as_dict() if run.realtime is not None else None,
    }
    summary.update(rec.whole_flight(run.handover.engagement.engaged_at_s))
    return summary
