"""rps-sim: the lockstep simulation from the command line.

    rps-sim CONFIG --out DIR [--set section.key=value ...] [--seed N] [--no-figures] [--no-rrd]
            [--engine auto|fast|reference]
    rps-sim margin CONFIG [--set ...] [--max-delay S] [--step S] [--fixed-predictor]
                   [--criterion settled|stable|linear|long] [--long-s S]
    rps-sim campaign SPEC --out DIR [--workers N] [--scheduler ADDRESS [--connect-timeout S]] [--batch-size B]
                     [--set ...]
    rps-sim plot DIR

CONFIG: a case file; a docs-style path such as configs/case2.toml that does not exist here is read
from the packaged copy. Exit codes: 0; 2 on a configuration or usage error (the message names it).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path

from rps_gcs.config import ConfigError, override_help
from rps_gcs.config.packaged import SIM_PACKAGE, resolve_config
from rps_gcs.safe_files import UnsafePath, write_atomic
from rps_gcs.preflight import check_out_dir, positive_seconds, rerun_executable, seed


def _config(text: str) -> Path:
    return resolve_config(text, SIM_PACKAGE, "case2.toml", "rps-sim")


def _run(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="rps-sim", description="Deterministic lockstep simulation of the rps loop.",
                                 epilog="rps-sim margin CONFIG [--set ...] [--max-delay S] [--step S]: the largest "
                                        "total link delay that still settles (rps-sim margin --help); "
                                        "rps-sim campaign SPEC "
                                        "--out DIR, rps-sim plot DIR: many scenarios on a Dask cluster "
                                        "(docs/campaigns.md)")
    ap.add_argument("config", help="a case file, e.g. configs/case2.toml")
    ap.add_argument("--out", required=True, help="output directory (metrics.json, figures/, run.rrd)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help=override_help("link.uplink_delay_s=0.5 --set controller.kind=lqr"))
    ap.add_argument("--seed", type=seed, default=None, metavar="N",
                    help="random seed, >= 0 (default: the config's sim.seed)")
    ap.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    ap.add_argument("--no-rrd", action="store_true", help="skip the Rerun recording")
    ap.add_argument("--engine", choices=("auto", "fast", "reference"), default="auto",
                    help="auto (default): the fast (numba) engine where it covers the config, else the reference "
                         "loop")
    a = ap.parse_args(argv)
    from rps_sim.config import load_sim_config
    from rps_sim.simulation import fast_engine_missing, simulate
    from rps_sim.metrics import compute

    out = check_out_dir(a.out)  # before the run: an unwritable --out is said at once, not after it
    cfg = load_sim_config(_config(a.config), a.sets, a.seed)
    if a.engine == "auto" and (why := fast_engine_missing()):
        print(f"rps-sim: the reference engine: {why}", file=sys.stderr)
    elif a.engine != "reference" and not fast_engine_missing():
        _say_if_compiling(cfg)
    if not a.no_figures and (why := missing_extra("sim", "matplotlib")):
        print(f"rps-sim: no figures: {why}", file=sys.stderr)
        a.no_figures = True
    result, engine = simulate(cfg, a.engine)
    metrics = compute(result) | {"engine": engine}
    write_atomic(out / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    if not a.no_figures:
        from rps_sim.figures import run_figures

        run_figures(result, out / "figures")
    if not a.no_rrd:
        from rps_sim.record import write_rrd

        write_rrd(result, out / "run.rrd")
    print(f"{metrics['name']}: {metrics['controller']}/{metrics['predictor']} up {metrics['uplink_delay_s']} s "
          f"down {metrics['downlink_delay_s']} s -> {metrics['status']}; IAE {metrics['iae_theta_rad_s']:.3f} rad·s, "
          f"final |e| {metrics['final_abs_error_rad']:.4f} rad, n_yc p-p (last 5 s) "
          f"{metrics['n_yc_peak_to_peak_last_5s_g']:.3f} g"
          + ("" if metrics["lambda_hat_final"] is None else f", lambda_hat {metrics['lambda_hat_final']:.3f} s") + "; "
          f"{metrics['sim_wall_s']:.2f} s wall ({engine} engine)")
    print(f"outputs: {out / 'metrics.json'}" + ("" if a.no_figures else f", {out / 'figures'}/*.png")
          + ("" if a.no_rrd else f", {out / 'run.rrd'} (open with: {rerun_executable() or 'rerun'} {out / 'run.rrd'})"))
    return 0


CRITERION_MEANS = {"linear": "the linearised sampled loop", "long": "a long run's envelope",
                   "settled": "one run's last 5 s", "stable": "one run's last 5 s, slow settles allowed"}


def _margin(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="rps-sim margin", description="The total link delay a loop tolerates "
                                 "(rps_sim.margin; docs/results.md, Delay margins).")
    ap.add_argument("config", help="a simulation config, e.g. configs/case2.toml (the packaged ones by name)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help=override_help("controller.kind=lqr"))
    ap.add_argument("--max-delay", type=float, default=3.0, help="largest total delay tried [s] (default 3)")
    ap.add_argument("--step", type=float, default=0.25, help="coarse scan step [s] (default 0.25; bisection "
                    "to 0.01 s)")
    ap.add_argument("--fixed-predictor", action="store_true",
                    help="hold the predictor at the config's nominal delays (predictor.*_delay_s, else "
                         "link.*_delay_s, --set applied) while the true link sweeps: the margin to a "
                         "mis-estimated delay")
    ap.add_argument("--criterion", choices=("settled", "stable", "linear", "long"), default="linear",
                    help="linear (default): the spectral radius of the loop linearised at trim and sampled at "
                         "the station rate (docs/results.md, Margins as stability); long: the envelope of a "
                         "long run (--long-s) decays; settled / stable: one run's last 5 s look calm (a slow "
                         "settle fails them: not a stability margin)")
    ap.add_argument("--long-s", type=float, default=120.0, help="run length of --criterion long [s] (default 120)")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    a = ap.parse_args(argv)
    from rps_sim.margin import delay_margin

    positive_seconds(a.max_delay, "--max-delay")
    positive_seconds(a.step, "--step")
    if a.step > a.max_delay:
        raise ValueError(f"--step {a.step:g}: larger than --max-delay {a.max_delay:g}")
    r = delay_margin(str(_config(a.config)), a.sets, a.max_delay, a.step, follow_predictor=not a.fixed_predictor,
                     criterion=a.criterion, long_s=a.long_s)
    if a.json:
        print(json.dumps({"margin_s": r.margin_s, "first_failure_s": r.first_failure_s,
                          "first_failure_status": r.first_failure_status, "at_grid_end": r.at_grid_end,
                          "stable_from_s": r.stable_from_s, "criterion": a.criterion,
                          "predictor_delay_s": r.predictor_s, "trace": r.trace}))
    else:
        for d, st in r.trace:
            print(f"  total delay {d:.3f} s: {st}")
        after = ("stable at the grid's end" if r.at_grid_end else
                 f"first failure at {r.first_failure_s:.3f} s: {r.first_failure_status}")
        held = ("" if r.predictor_s is None else
                f", the predictor held at {r.predictor_s[0]:g} s up + {r.predictor_s[1]:g} s down")
        print(f"delay margin (criterion {a.criterion}: {CRITERION_MEANS[a.criterion]}{held}): {r.label} ({after})")
    return 0


def _campaign(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="rps-sim campaign", description="Many scenarios from one SPEC file, on a "
                                 "Dask cluster; resumable (docs/campaigns.md).")
    ap.add_argument("spec", help="a campaign SPEC, e.g. configs/campaigns/delay_vs_estimate_error.toml")
    ap.add_argument("--out", required=True, help="output directory (results.parquet, campaign.json, parts/)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786, instead of a LocalCluster")
    ap.add_argument("--connect-timeout", type=float, default=None, metavar="S",
                    help="seconds the --scheduler has to answer (default 10)")
    ap.add_argument("--batch-size", type=int, default=None,
                    help="scenarios per Dask task (default: 8 tasks a worker, in multiples of 8, 8 to 200)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help=override_help("controller.kind=lqr", "config value of every scenario")
                    + "; added to the spec's set (so to its hash)")
    a = ap.parse_args(argv)
    if why := missing_extra("campaign", "dask", "distributed", "pyarrow"):
        raise ValueError(f"campaign: {why}")
    from rps_sim.campaign.run import run_campaign

    if a.workers < 1 or (a.batch_size is not None and a.batch_size < 1):
        raise ValueError(f"--{'workers' if a.workers < 1 else 'batch-size'}: must be >= 1")
    positive_seconds(a.connect_timeout, "--connect-timeout")
    out = check_out_dir(a.out)
    s = run_campaign(_config(a.spec), out, a.workers, a.scheduler, a.batch_size, extra_set=a.sets,
                     connect_timeout_s=a.connect_timeout)
    rate = s["throughput_scenario_s_per_wall_s"]
    where = f"on {s['workers']} workers ({s['scheduler']})" if s["scheduler"] else "(all done before: no cluster)"
    print(f"{s['scenario_count']} scenarios ({s['scenarios_run']} run, {s['scenarios_resumed']} resumed) {where}: "
          f"{s['statuses']}; "
          f"{s['scenario_seconds_simulated']:.0f} scenario-s in {s['run_wall_s']:.1f} s"
          + (f" ({rate:.1f} scenario-s per wall s)" if rate else ""))
    print(f"outputs: {out / 'results.parquet'}, {out / 'campaign.json'} (figures: rps-sim plot {out})")
    for f in s["failed_chunks"]:
        print(f"rps-sim campaign: not finished: {f}", file=sys.stderr)
    if s["failed_chunks"]:
        print("rps-sim campaign: run the same command again to retry them", file=sys.stderr)
        return 1
    return 0


def _plot(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="rps-sim plot", description="Figures of a campaign, from results.parquet.")
    ap.add_argument("dir", help="a campaign's --out directory")
    a = ap.parse_args(argv)
    if why := missing_extra("campaign", "matplotlib", "pyarrow"):
        raise ValueError(f"plot: {why}")
    from rps_sim.campaign.plot import plot_campaign

    written = plot_campaign(Path(a.dir))
    print(f"figures: {', '.join(str(p) for p in written)}")
    return 0


def _say_if_compiling(cfg) -> None:
    """The first fast run after an install or an update compiles the kernels: minutes, said."""
    from rps_sim.fast import jit_cache, supports

    if supports(cfg) is None and not jit_cache.is_warm():
        print("rps-sim: compiling the fast engine's kernels: once after an install or an update, about 2.5 min "
              "on 2 idle cores and longer on a busy machine (--engine reference runs without them)",
              file=sys.stderr, flush=True)


def missing_extra(extra: str, *modules: str) -> str | None:
    """Which of ``modules`` (those of the ``extra``) is not installed, said with the pip command."""
    absent = [m for m in modules if importlib.util.find_spec(m) is None]
    return f"{', '.join(absent)} not installed (pip install 'rps[{extra}]')" if absent else None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        if argv and argv[0] in ("margin", "campaign", "plot"):
            return {"margin": _margin, "campaign": _campaign, "plot": _plot}[argv[0]](argv[1:])
        return _run(argv)
    except ConfigError as exc:
        print(f"rps-sim: config error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # --out, --max-delay, --step, another spec's --out, --engine fast it does not cover
        print(f"rps-sim: {exc}", file=sys.stderr)
        return 2
    except UnsafePath as exc:  # a planted symlink among the outputs (issue 28)
        print(f"rps-sim: {exc.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rps-sim: interrupted (a campaign resumes with the same command)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
