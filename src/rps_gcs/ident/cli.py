"""rps-ident: fit the station's airframe model to a real vehicle, and write an airframe profile.

    rps-ident fly  --config configs/gcs_arduplane.toml --connect udpin:127.0.0.1:14550 --out DIR \\
                   --profile-out configs/airframes/NAME.toml --engage [--amplitude-g 0.15] [--set K=V ...]
    rps-ident tlog DIR/gcs.tlog --profile-out FILE [--name NAME]

``fly`` takes control (GUIDED with --engage, through the same adapter, limits, airspeed hold and
stall protection as rps-gcs), flies an open-loop load-factor excitation (doublets of
``--amplitude-g`` about the level-flight command; each one's pitch change sums to zero, so the
attitude comes back), hands the previous mode back, then fits its own tlog exactly as ``tlog``
does. The fit uses timestamps, never arrival times (rps_gcs.ident.tlog), so it works through
the link delay. Exit codes: 0, 1 when the fit fails, 2 on a usage or configuration error.
"""

from __future__ import annotations

from rps_gcs.realtime import add_realtime_arguments, realtime_request, run_loop, single_threaded_blas

single_threaded_blas()

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

from rps_gcs.config import ConfigError, override_help  # noqa: E402
from rps_gcs.preflight import sysid  # noqa: E402
from rps_gcs.safe_files import write_atomic  # noqa: E402
from rps_gcs.constants import G_MPS2  # noqa: E402

# (duration [s], sign): three doublets of different widths, rests between them
PATTERN = ((1.5, 1), (3.0, -1), (1.5, 1), (4.0, 0), (0.75, -1), (1.5, 1), (0.75, -1), (4.0, 0),
           (1.0, 1), (2.0, -1), (1.0, 1), (4.0, 0))
PATTERN_S = sum(d for d, _ in PATTERN)
MAX_AMPLITUDE_G = 0.5
HOLD_S = 6.0  # the excitation's pull back to level flight


def excitation_g(tau_s: float, amplitude_g: float, start_s: float) -> float:
    """The incremental load command of the excitation at time tau_s after engagement."""
    t = tau_s - start_s
    if t < 0:
        return 0.0
    for d, sign in PATTERN:
        if t < d:
            return sign * amplitude_g
        t -= d
    return 0.0


def build_profile(series, name: str, source: str):
    """Fit the tlog's excitation and return (AirframeProfile, report dict)."""
    import numpy as np

    from rps_gcs.airframe import AirframeProfile
    from rps_gcs.ident.fit import fit_load_response
    from rps_gcs.ident.tlog import timing

    tm = timing(series)
    t_cmd = np.asarray(series.t_cmd_s)
    u = np.asarray(series.n_yc_g) - 1.0
    active = np.nonzero(np.abs(u) > 0.02)[0]
    if active.size == 0:
        raise ValueError("no excitation in the tlog (the command never left level flight by 0.02 g)")
    lo, hi = t_cmd[active[0]] - 3.0, t_cmd[active[-1]] + 5.0
    keep = (t_cmd >= lo) & (t_cmd <= hi)
    t_load = tm.to_station_s(np.asarray(series.t_load_vehicle_s))
    keep_l = (t_load >= lo) & (t_load <= hi + 1.5)
    fit = fit_load_response(t_cmd[keep], u[keep], t_load[keep_l], np.asarray(series.n_y_g)[keep_l] - 1.0)
    vehicle_delay = max(fit.dead_time_s - tm.uplink_s, 0.0)
    t_air = np.asarray(series.airspeed_arrival_wall_s) - tm.wall_at_station_zero_s
    air = np.asarray(series.airspeed_mps)[(t_air >= lo) & (t_air <= hi)]
    if air.size == 0:
        raise ValueError("no airspeed (VFR_HUD) in the excitation window")
    t_thr = np.asarray(series.t_thrust_s)
    thr = np.asarray(series.thrust)[(t_thr >= lo) & (t_thr <= hi)] if series.thrust else np.array([])
    prof = AirframeProfile(
        name=name, V_trim_mps=float(np.median(air)), T_bar_s=fit.T_s, vehicle_delay_s=min(vehicle_delay, 2.0),
        load_gain=min(max(fit.gain, 0.2), 5.0), trim_thrust=float(np.median(thr)) if thr.size else 0.5,
        source=source, fit_rms_g=fit.rms_g, fit_r2=fit.r2, T_bar_std_s=fit.T_std_s,
        vehicle_delay_std_s=fit.dead_time_std_s, samples=fit.samples)
    report = {"fit": fit.__dict__, "timing": tm.__dict__, "vehicle_delay_s": vehicle_delay,
              "window_s": [float(lo), float(hi)], "airspeed_mps": {"median": float(np.median(air)),
                                                                    "min": float(air.min()), "max": float(air.max())}}
    return prof, report


def _fit_and_write(tlog: Path, profile_out: Path, name: str, source: str, station_sysid: int) -> int:
    from rps_gcs.airframe import write_profile
    from rps_gcs.ident.tlog import read_tlog

    try:
        prof, report = build_profile(read_tlog(tlog, station_sysid), name, source)
    except ValueError as exc:
        print(f"rps-ident: cannot fit {tlog}: {exc}", file=sys.stderr)
        return 1
    f = report["fit"]
    print(f"rps-ident: T_bar = {prof.T_bar_s:.3f} s (+-{prof.T_bar_std_s:.3f}), dead time {f['dead_time_s']:.3f} s "
          f"= uplink {report['timing']['uplink_s']:.3f} s + vehicle {prof.vehicle_delay_s:.3f} s "
          f"(+-{prof.vehicle_delay_std_s:.3f}), gain {prof.load_gain:.3f}, V_trim {prof.V_trim_mps:.2f} m/s, "
          f"trim thrust {prof.trim_thrust:.3f}; residual {prof.fit_rms_g:.4f} g rms, R^2 {prof.fit_r2:.3f} "
          f"over {prof.samples} samples")
    if prof.fit_r2 < 0.5:
        print("rps-ident: WARNING: the model explains less than half of the load variance; "
              "do not fly this profile without looking at the data", file=sys.stderr)
    header = (f"rps-ident airframe profile: {name}\nmade by: {source}\n"
              f"fit: R^2 {prof.fit_r2:.3f}, residual {prof.fit_rms_g:.4f} g rms, {prof.samples} samples\n"
              "the station's gains follow from this by rps_gcs/airframe/rules.py (docs/real-autopilot.md)")
    profile_out.parent.mkdir(parents=True, exist_ok=True)
    write_profile(profile_out, prof, header)
    write_atomic(profile_out.with_suffix(".fit.json"), json.dumps(report, indent=1) + "\n")
    print(f"rps-ident: wrote {profile_out} (and {profile_out.with_suffix('.fit.json').name})")
    return 0


def main(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    return _run(a)


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="rps-ident", description=__doc__.splitlines()[0],
                                 epilog="rps-ident fly --help, rps-ident tlog --help: each mode's options")
    sub = ap.add_subparsers(dest="mode", required=True)
    fly = sub.add_parser("fly", help="fly the excitation, then fit", description="Take control, fly the excitation "
                         "(doublets of --amplitude-g), hand control back, fit the flight's own tlog.")
    fly.add_argument("--config", default=None, help="station config (default: the packaged gcs_arduplane.toml)")
    fly.add_argument("--connect", default="udpin:127.0.0.1:14550",
                     help="where the vehicle is, as rps-gcs --connect (default %(default)s)")
    fly.add_argument("--out", required=True, metavar="DIR",
                     help="output directory: the flight's gcs.tlog, summary.json, run.rrd (required)")
    fly.add_argument("--engage", action="store_true",
                     help="take control: request GUIDED (ArduPlane) / OFFBOARD (PX4), hand back on exit")
    fly.add_argument("--amplitude-g", type=float, default=0.15, metavar="G",
                     help=f"the excitation's load amplitude about 1 g [g], in (0, {MAX_AMPLITUDE_G}] "
                          "(default %(default)s)")
    fly.add_argument("--start-s", type=float, default=8.0, metavar="S",
                     help="level flight after engaging, before the excitation [s] (default %(default)s)")
    fly.add_argument("--set", dest="sets", action="append", default=[], metavar="SECTION.KEY=VALUE",
                     help=override_help("predictor.V_mps=22", "station config value") + "; as rps-gcs --set")
    add_realtime_arguments(fly)  # as rps-gcs: the excitation is flown by the same station loop
    tl = sub.add_parser("tlog", help="fit an existing tlog", description="Fit the load response in a tlog that "
                        "holds an excitation (rps-ident fly's, or any flight with the station's commands in it).")
    tl.add_argument("tlog", help="a telemetry log holding the station's commands and the telemetry (the gcs.tlog of "
                         "rps-gcs or rps-ident fly)")
    tl.add_argument("--station-sysid", type=sysid, default=255, metavar="SYSID",
                    help="the MAVLink system id (1-255) whose SET_ATTITUDE_TARGETs in the tlog are the commands; "
                         "rps-gcs's station.sysid (default %(default)s)")
    for p in (fly, tl):
        p.add_argument("--profile-out", required=True, metavar="PATH",
                       help="the airframe profile to write (TOML; a PATH.fit.json beside it holds the fit report; "
                            "required)")
        p.add_argument("--name", default="airframe",
                       help="the profile's name, written into it (default %(default)s)")
    return ap


def _run(a: argparse.Namespace) -> int:
    profile_out = Path(a.profile_out)
    for p in (profile_out, profile_out.with_suffix(".fit.json")):
        if p.is_symlink():  # said before the flight, not after it (issue 28)
            print(f"rps-ident: --profile-out: {p}: is a symbolic link; refusing to write through it", file=sys.stderr)
            return 2
    if a.mode == "tlog":
        if not Path(a.tlog).is_file():
            print(f"rps-ident: {a.tlog}: no such file", file=sys.stderr)
            return 2
        return _fit_and_write(Path(a.tlog), Path(a.profile_out), a.name, f"rps-ident tlog {a.tlog}",
                              a.station_sysid)
    return _fly(a)


def _fly(a) -> int:
    from rps_gcs.config.gcs import load_gcs_config
    from rps_gcs.config.packaged import STATION_PACKAGE, resolve_config
    from rps_gcs.connection import parse_connection
    from rps_gcs.preflight import check_out_dir

    if not 0.0 < a.amplitude_g <= MAX_AMPLITUDE_G:
        print(f"rps-ident: --amplitude-g: must lie in (0, {MAX_AMPLITUDE_G}] g (a bounded excitation)",
              file=sys.stderr)
        return 2
    duration = a.start_s + PATTERN_S + 3.0
    sets = list(a.sets) + [f"station.profile_duration_s={duration}", "reference.profile.kind=hold",
                           "airframe.profile=\"\""]
    if a.engage:
        sets.append("adapter.engage=true")
    try:
        cfg = load_gcs_config(resolve_config(a.config, STATION_PACKAGE, "gcs_arduplane.toml", "rps-ident"), sets)
        endpoint = parse_connection(a.connect, "--connect")
        out = check_out_dir(a.out)
    except (ConfigError, ValueError) as exc:
        print(f"rps-ident: {exc}", file=sys.stderr)
        return 2
    from rps_gcs.display.footer import quiet_footer_warning

    quiet_footer_warning()  # before rerun is imported; the footer is written when the run ends
    from rps_gcs.process import GcsProcess
    from rps_gcs.shell.transport import OpenError

    proc = GcsProcess(cfg, endpoint, out)

    def command(tau_s: float, tick) -> float:
        # level flight plus the excitation (the adapter's carrier then pitches at g u / V), plus a
        # slow pull towards level flight (time constant HOLD_S) so the open-loop flight cannot
        # wander off; the fit uses the command actually sent, so this costs it nothing
        gamma = tick.theta_pred_rad if math.isfinite(tick.theta_pred_rad) else 0.0
        speed = getattr(proc, "speed_mps", cfg.predictor.V_mps)
        return math.cos(gamma) + excitation_g(tau_s, a.amplitude_g, a.start_s) - speed / G_MPS2 * gamma / HOLD_S

    proc.command_override = command
    try:
        rt = realtime_request(a)
        summary = run_loop(proc.run(None, stop_after_engaged_s=duration, realtime=rt), rt)
    except OpenError as exc:  # the port is taken, the device is missing
        print(f"rps-ident: {exc}", file=sys.stderr)
        return 2
    if summary.get("engaged_at_s") is None:
        print("rps-ident: never engaged (no telemetry, or the autopilot's limits were not read)", file=sys.stderr)
        return 1
    src = f"rps-ident fly --amplitude-g {a.amplitude_g} ({a.connect}, {a.config})"
    return _fit_and_write(out / "gcs.tlog", Path(a.profile_out), a.name, src, cfg.station.sysid)


if __name__ == "__main__":
    sys.exit(main())
