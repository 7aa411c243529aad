"""The live flights more than one place flies: the reliability suite's hostile link with its 2 s
outage, its changing delay (tests/reliability) and its short soak, which bench/reliability_figures.py
and bench/soak.py fly again for the figures and the long run."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np
import psutil

from tests.support.links import SwitchingRelay
from tests.support.procs import emu_stats, free_port, realtime, start_emu, start_gcs, stop, summary

# ``rate 1mbit`` keeps netem's queue FIFO (as a radio modem's), so the ±200 ms jitter does not
# also reorder almost every packet; without it the station never engages (finding 6)
HOSTILE = "delay 250ms 200ms loss gemodel 6% 14% 100% 0% duplicate 5% reorder 10% rate 1mbit"
OUTAGE_AFTER_ENGAGED_S, OUTAGE_S = 3.0, 2.0  # in the manoeuvre: the step begins 1 s after engaging
# Every flight here in the real-time mode where permitted (busy_host.realtime): they time failsafes,
# an outage and a delay change; beside two CPU hogs at normal priority they did not hold.
RT = realtime()
# From Popen to engaged: the processes' start-up (imports, at normal priority) and the engagement.
# A loaded run (load 12 on 2 cores) saw a station start listening ~7 s after its Popen and the
# 12 s this wait allowed ran out while it still waited for its vehicle; the flight's timing is bounded by
# its --duration, which counts from the station's start, not by this.
ENGAGE_LIMIT_S = 30.0
# the vehicles' runs are bounds (stopped after their stations, whose start-up can take longer)
VEHICLE_MORE_S = 60.0


def wait_engaged(out, limit_s: float = ENGAGE_LIMIT_S) -> bool:
    """Bounded wait for the station's "engaged" event in its log."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        log = out / "gcs.out"
        if log.exists() and "engaged:" in log.read_text(errors="replace"):
            return True
        time.sleep(0.1)
    return False


def fly_hostile(out, duration_s: float = 18.0) -> dict:
    port = free_port()
    gcs = start_gcs(out, f"udpin:127.0.0.1:{port}", duration_s, extra=RT)
    time.sleep(0.3)
    emu = start_emu(out / "emu.log", f"udpout:127.0.0.1:{port}", duration_s + VEHICLE_MORE_S, HOSTILE, HOSTILE, 3,
                    extra=RT)
    t_start = time.monotonic()
    try:
        assert wait_engaged(out), "the station never engaged on the hostile link"
        time.sleep(OUTAGE_AFTER_ENGAGED_S)
        emu.send_signal(signal.SIGSTOP)
        t_stop = time.monotonic() - t_start
        time.sleep(OUTAGE_S)
        emu.send_signal(signal.SIGCONT)
        gcs.wait(timeout=duration_s + 20)
    finally:
        emu.send_signal(signal.SIGCONT)
        stop(gcs, emu)
    return {"summary": summary(out), "emu": emu_stats(out / "emu.log"), "t_stop_s": t_stop}


def fly_switching(out, horizon: str, duration_s: float = 20.0, switch=(5.0, 11.0)):
    """Station (udpin) <- relay -> emulator (udpout, no impairment of its own)."""
    port = free_port()
    a, b = switch
    relay = SwitchingRelay(port, lambda t: 0.40 if a <= t < b else 0.15)
    sets = ["link.uplink_delay_s=0.15", "link.downlink_delay_s=0.15", f"predictor.horizon={horizon}",
            "reference.profile.kind=doublet", "reference.profile.amplitude_rad=0.2",
            "reference.profile.width_s=5.0"]
    gcs = start_gcs(out, f"udpin:127.0.0.1:{port}", duration_s, *sets, extra=RT)
    time.sleep(0.3)
    relay.start()
    emu = start_emu(out / "emu.log", f"udpout:127.0.0.1:{relay.vehicle_port}", duration_s + VEHICLE_MORE_S,
                    "delay 0ms", "delay 0ms", 1, extra=RT)
    return gcs, emu, relay


def finish_switching(run, timeout_s=90):  # a bound: start-up on a busy host took tens of s
    gcs, emu, relay = run
    try:
        gcs.wait(timeout=timeout_s)
    finally:
        stop(gcs, emu)
        relay.stop()



# the short soak (tests/reliability/test_reliability_soak_short.py) and bench/soak.py's long one
def anon_rss_bytes(proc: psutil.Process) -> int:
    """RssAnon from /proc/PID/status (Linux); the whole RSS where that is not available."""
    try:
        for line in Path(f"/proc/{proc.pid}/status").read_text().splitlines():
            if line.startswith("RssAnon:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return proc.memory_info().rss


def soak(out, duration_s: float, telemetry_hz: float = 100.0):
    port = free_port()
    # a doublet (back to level flight after 11 s): a held 0.35 rad climb for 30 min would leave
    # the atmosphere (126 km); the metrics window is the default 30 s profile
    gcs = start_gcs(out, f"udpin:127.0.0.1:{port}", duration_s, f"station.telemetry_rate_hz={telemetry_hz}",
                    "reference.profile.kind=doublet", "reference.profile.amplitude_rad=0.2",
                    "reference.profile.width_s=5.0", extra=realtime())
    time.sleep(0.3)
    # both real-time where permitted: the soak counts telemetry samples (> 80 % of 100 Hz); beside
    # two CPU hogs at normal priority a station got 2 672 in 57 s, its share of a core too small
    # + 60 s: a bound, it is stopped after the station (whose start-up can take seconds longer)
    emu = start_emu(out / "emu.log", f"udpout:127.0.0.1:{port}", duration_s + 60, extra=realtime())
    pg, pe = psutil.Process(gcs.pid), psutil.Process(emu.pid)
    t0 = time.monotonic()
    rows = []
    try:
        while gcs.poll() is None and time.monotonic() - t0 < duration_s + 15:
            try:
                rows.append((time.monotonic() - t0, anon_rss_bytes(pg), anon_rss_bytes(pe)))
            except (psutil.NoSuchProcess, ValueError):
                break
            time.sleep(1.0)
        gcs.wait(timeout=30)
    finally:
        stop(gcs, emu)
    return np.array(rows), summary(out)


def last_third_slope(t, rss):
    k = t >= t[-1] * 2 / 3
    return float(np.polyfit(t[k], rss[k], 1)[0])
