"""summary.json: what one rps-gcs run says about itself (configuration, link, vehicle, counters,
timing, tracking). Read from the process's parts at the end of the run (and by tests)."""

from __future__ import annotations

from dataclasses import asdict
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rps_gcs.process import GcsProcess


def _configuration(proc: GcsProcess) -> dict:
    cfg, p = proc.cfg, proc.station.predictor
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


def _link(proc: GcsProcess) -> dict:
    best, est = proc.ep.sync.best(proc.now()), proc.link.estimate
    return {
        "measured_rtt_s": best.rtt_s if best else None,
        "measured_uplink_s": est.uplink_s if est.valid else None,
        "measured_downlink_s": est.downlink_s if est.valid else None,
        "clock_offset_s": best.offset_s if best else None,
        "suspect_at_end": proc.link.suspect or None,
        "spread": proc.link.spread(),  # the trusted estimate once a second over the flight
        "clock_offset_leaps_refused": proc.ep.sync.jumps_refused,
        "max_horizon_s": proc.cfg.predictor.max_horizon_s,
        "peer_changes_refused": getattr(proc.transport, "peer_changes_refused", 0),
        "full_reads": getattr(proc.transport, "full_reads", 0),  # full 64-datagram reads: a backlog or a flood
        "counters": asdict(proc.ep.counters),
        "signing": ({"enabled": True, **proc.ep.signing_counters.as_dict()} if proc.ep.signing_key
                    else {"enabled": False}),
    }


def _autopilot(proc: GcsProcess) -> dict:
    ho = proc.handover
    ad = ho.adapter
    speed_hold = getattr(ad, "speed_hold", None)
    return {
        "adapter": ad.name if ad else None,
        "adapter_clamped": getattr(ad, "clamped", None),
        "adapter_rejected_non_finite": getattr(ad, "rejected_nonfinite", None),
        "stall_protections": getattr(ad, "protections", None),
        "autopilot_params": dict(ho.params.values),
        "speed_hold": speed_hold.p.model_dump() if speed_hold is not None else None,
        "aborted": ho.engagement.aborted,
        "engaged_at_s": ho.engagement.engaged_at_s,
        "found_gamma_rad": proc.seat.found_rad if ho.engagement.engaged else None,  # the reference's start
        "found_at_s": proc.seat.found_at_s,  # engagement, or the adapter taking pitch after a roll-out
        "commanded_pitch_rad": proc.record.pitch_summary(),
        "mode": {**ho.engagement.as_dict(), "last_seen": proc.ep.vehicle_custom_mode},
    }


def flight_summary(proc: GcsProcess) -> dict:
    rec, out = proc.record, proc.outputs
    summary = {
        **_configuration(proc), **_link(proc), **_autopilot(proc),
        "lambda_hat_final": proc.station.spasm.lambda_hat if proc.station.spasm else None,
        "unix_at_zero_s": proc.ep.unix_at_zero_s,  # the wall clock at station time 0 (events' t_s)
        "ticks": rec.tick_count, "telemetry_samples": rec.sample_count, "stale_samples": rec.stale_samples,
        "non_finite_ticks": proc.station.non_finite_ticks,
        "sample_age_bound_s": proc.age_bound_s,
        "samples_over_age": rec.samples_over_age, "backlog_dropped": rec.backlog_dropped,
        "stream_rerequests": proc.intake.stream_watch.requests,
        "stale_ticks": proc.station.stale_ticks,
        "health": proc.health.as_dict(),
        "events": out.events, "events_coalesced": out.event_log.coalesced, "events_dropped": out.event_log.dropped,
        "output_errors": dict(out.errors), "tlog_frames_dropped": out.tlog.dropped,
        "control_tick_overruns": rec.overruns,
        "internal_errors": proc.errors + proc.transport.errors,
        "manual_control_received": proc.seat.manual.received,
        "timing": rec.timing(),
        "realtime": proc.realtime.as_dict() if getattr(proc, "realtime", None) is not None else None,
    }
    summary.update(rec.whole_flight(proc.handover.engagement.engaged_at_s))
    return summary
