"""rps-emu's lines for a person: the process logs JSON records (``--json`` prints them as they
are, for machines); this turns each into one readable line (pure)."""

from __future__ import annotations

import json


def _stats(d: dict) -> str:
    io, core = d.get("io", {}), d.get("core", {})
    late_p99 = (d.get("late_ms") or {}).get("p99", d.get("late_ms_p99"))  # the shared lateness shape
    return (f"t {d.get('t_s', 0):.1f} s, mode {d.get('mode')}, rx {io.get('rx_datagrams', 0)} / tx "
            f"{io.get('tx_datagrams', 0)} datagrams, no peer {io.get('tx_no_peer', 0)}, ticks {d.get('ticks')} "
            f"(overruns {d.get('overruns')}, late p99 {late_p99} ms), cpu {d.get('cpu_pct')}%"
            + (f", failsafe entries {core['failsafe_entries']}" if core.get("failsafe_entries") else ""))


def human_line(record: str) -> str:
    """One JSON record of EmuProcess.log as a line; a line that is not JSON is returned as it is."""
    try:
        d = json.loads(record)
    except ValueError:
        return record
    if not isinstance(d, dict):
        return record
    ev = d.get("event")
    if ev == "ready":
        plant = f": {d['plant']}" if d.get("plant") else ""
        return (f"rps-emu: ready on {d.get('endpoint')} (local port {d.get('bound_port')}), sysid {d.get('sysid')}, "
                f"plant {d.get('plant_rate_hz', 0):.0f} Hz{plant}")
    if ev in ("stats", "exit"):
        return f"rps-emu: {'exit' if ev == 'exit' else 'stats'}: {_stats(d)}"
    if ev == "internal_error":
        return f"rps-emu: internal error (the vehicle flies on):\n{d.get('traceback', '')}"
    rest = ", ".join(f"{k} {v}" for k, v in d.items() if k != "event")
    return f"rps-emu: {ev}: {rest}"
