"""The bar to beat: a plain PI on the flight-path angle flying ArduPlane's GUIDED pitch angle.

    python bench/pi_station.py --connect udpin:127.0.0.1:14550 --out DIR --duration 50 [--kp 0.3 --ki 0.3]

pitch = trim + gamma_ref + Kp e + Ki integral(e), e = gamma_ref - gamma (the delayed GLOBAL_POSITION_INT
as it arrives, no prediction), 20 Hz, fixed thrust or (``--speed-hold CONFIG``) the same airspeed
hold rps-gcs flies with that config (rps_gcs.control.speed_hold, the profile's trim), so the
comparison is of the pitch loops alone; gains per delay from bench/pi_tuning.py. Like rps-gcs it
rolls out before taking pitch and starts its trim and reference there (``--no-roll-out``: the old
baseline, which takes the banked turn's pitch as its trim), and flies the same prefiltered
reference (../shared/sitl/README.md, "The bar to beat"). Not a product: a baseline for docs/real-autopilot.md,
flown by tests/sitl/harness.py --station pi. It writes a summary.json with the keys the harness reads.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from rps_gcs.pilot.reference import Prefilter, PrefilterParams, ProfileParams, raw_command

GUIDED = 15


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", default="udpin:127.0.0.1:14550")
    ap.add_argument("--out", required=True)
    ap.add_argument("--duration", type=float, default=50.0)
    ap.add_argument("--kp", type=float, default=0.3)
    ap.add_argument("--ki", type=float, default=0.3)
    ap.add_argument("--thrust", type=float, default=0.6)
    ap.add_argument("--rate-hz", type=float, default=20.0)
    ap.add_argument("--kind", default="step")
    ap.add_argument("--amplitude-rad", type=float, default=0.08)
    ap.add_argument("--start-s", type=float, default=8.0)
    ap.add_argument("--width-s", type=float, default=5.0)
    ap.add_argument("--profile-duration-s", type=float, default=40.0)
    ap.add_argument("--no-roll-out", action="store_true", help="take pitch at once (the old baseline)")
    ap.add_argument("--speed-hold", metavar="CONFIG", help="thrust from this rps-gcs config's airspeed hold")
    ap.add_argument("--sweep-f0-hz", type=float, default=0.02)
    ap.add_argument("--sweep-f1-hz", type=float, default=0.5)
    ap.add_argument("--sweep-duration-s", type=float, default=30.0)
    a = ap.parse_args(argv)
    hold = None
    if a.speed_hold:
        from rps_gcs.config.gcs import load_gcs_config
        from rps_gcs.control.speed_hold import SpeedHold

        hold = SpeedHold(load_gcs_config(a.speed_hold).adapter.speed_hold)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    now = lambda: time.monotonic() - t0  # noqa: E731
    m = mavutil.mavlink_connection(a.connect.replace("udpin:", "udpin:"), source_system=255, source_component=190)
    hb = m.wait_heartbeat(timeout=30)
    if hb is None:
        print("pi_station: no heartbeat", file=sys.stderr)
        return 1
    mode_before = hb.custom_mode
    for msg_id in (33, 30, 74):  # GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD
        m.mav.command_long_send(1, 1, 511, 0, msg_id, 1e6 / a.rate_hz, 0, 0, 0, 0, 0)
    events, syncs = [], []
    gamma = pitch = airspeed = roll = None
    taken_at = level_since = None  # the same roll-out as rps-gcs's ardupilot adapter: pitch once wings level
    found = 0.0
    last_sync = last_hb = 0.0
    deadline = now() + 20.0
    engaged_at = None
    profile = ProfileParams(kind=a.kind, amplitude_rad=a.amplitude_rad, start_s=a.start_s, width_s=a.width_s,
                            sweep_f0_hz=a.sweep_f0_hz, sweep_f1_hz=a.sweep_f1_hz,
                            sweep_duration_s=a.sweep_duration_s)
    pre = PrefilterParams()
    dt = 1.0 / a.rate_hz
    pf = Prefilter(pre, dt)
    integ = trim = 0.0
    next_tick = now()
    while now() < (engaged_at + a.duration if engaged_at is not None else deadline):
        t = now()
        if t - last_hb > 1.0:
            m.mav.heartbeat_send(6, 8, 0, 0, 4)
            last_hb = t
        if t - last_sync > 0.5:
            m.mav.timesync_send(0, int(t * 1e9))
            last_sync = t
        msg = m.recv_match(blocking=True, timeout=max(next_tick - now(), 0.001))
        if msg is not None:
            k = msg.get_type()
            if k == "GLOBAL_POSITION_INT":
                gamma = math.atan2(-msg.vz * 0.01, math.hypot(msg.vx * 0.01, msg.vy * 0.01))
            elif k == "ATTITUDE":
                pitch, roll = msg.pitch, msg.roll
            elif k == "VFR_HUD":
                airspeed = msg.airspeed
            elif k == "TIMESYNC" and msg.tc1 != 0:
                arr = now()
                rtt = arr - msg.ts1 * 1e-9
                if 0 <= rtt < 10:
                    syncs.append((rtt, 0.5 * (msg.ts1 * 1e-9 + arr) - msg.tc1 * 1e-9))
        if now() < next_tick:
            continue
        next_tick += dt
        if engaged_at is None:
            if gamma is None or pitch is None or len(syncs) < 2:
                continue
            engaged_at = now()
            if a.no_roll_out:
                taken_at, trim = now(), pitch - gamma  # the angle of attack, if the wings are level
            m.mav.command_long_send(1, 1, 176, 0, 1, GUIDED, 0, 0, 0, 0, 0)
            events.append({"t_s": engaged_at, "text": "engaged"})
        tau = now() - engaged_at
        if taken_at is None and not a.no_roll_out:  # roll only (0xC6): ArduPlane keeps pitch and throttle
            level = roll is not None and abs(roll) <= math.radians(3.0)
            level_since = (level_since or now()) if level else None
            if level_since is None or now() - level_since < 0.5:
                m.mav.set_attitude_target_send(int(now() * 1000) & 0xFFFFFFFF, 1, 1, 0xC6, [1, 0, 0, 0], 0, 0, 0, 0)
                continue
        if taken_at is None:  # bumpless: the trim and the reference from the wings-level flight found
            taken_at, found, trim = now(), gamma, pitch - gamma
            pf.state[:] = (found, 0.0)
            events.append({"t_s": taken_at, "text": f"wings level: taking pitch at gamma {found:+.4f} rad"})
        ref = pf.x_c
        pf.step(found if tau < profile.start_s else raw_command(profile, min(tau, a.profile_duration_s)))
        e = ref - gamma
        integ += e * dt
        theta = min(max(trim + ref + a.kp * e + a.ki * integ, math.radians(-15)), math.radians(20))
        q = [math.cos(theta / 2), 0.0, math.sin(theta / 2), 0.0]
        thrust = a.thrust if hold is None else hold.update(now(), airspeed, gamma)
        m.mav.set_attitude_target_send(int(now() * 1000) & 0xFFFFFFFF, 1, 1, 0x84, q, 0, 0, 0, thrust)
    events.append({"t_s": now(), "text": f"disengage: handing back custom_mode {mode_before}"})
    for _ in range(2):
        m.mav.command_long_send(1, 1, 176, 0, 1, mode_before, 0, 0, 0, 0, 0)
    rtt, offset = min(syncs) if syncs else (None, None)
    summary = {"engaged_at_s": engaged_at, "clock_offset_s": offset, "found_gamma_rad": found,
               "found_at_s": taken_at, "measured_rtt_s": rtt,
               "control_rate_hz": a.rate_hz, "profile_duration_s": a.profile_duration_s,
               "reference": {"profile": profile.model_dump(), "prefilter": pre.model_dump()},
               "events": events, "mode": {"before": mode_before}, "internal_errors": 0, "stall_protections": 0,
               "speed_hold": hold.p.model_dump() if hold is not None else None, "autopilot_params": {},
               "controller": f"pi kp={a.kp} ki={a.ki}"}
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
