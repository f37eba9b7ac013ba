"""The ``dcee-abs`` command line.

``dcee-abs run`` brakes once and prints a summary (or one JSON object with
``--json``); ``--out DIR`` adds a plot and the time series.  A user mistake
gets one line on stderr naming the bad value and exit status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import inspect
import json
import math
import sys

from . import __version__
from .control import CONTROLLERS, DCEEController, make_controller
from .errors import InputError
from .estimation.rpf import check_particle_count
from .faults import FaultySensors
from .sensors import make_sensors
from .vehicle.actuator import parse_actuator
from .road import DistanceSwitchRoad, TimeSwitchRoad, parse_road, parse_surface

#: Particles of ``--observer rpf`` unless ``--particles`` says otherwise.
DEFAULT_PARTICLES = 1000
#: Particles of DCEE's own filter unless ``--particles`` says otherwise.
DCEE_PARTICLES = inspect.signature(DCEEController).parameters["particles"].default
#: Retrogressive trigger unless ``--trigger`` says otherwise.
DEFAULT_TRIGGER = "innovation"

#: Files ``run --out`` writes (an older run's are removed first).
RUN_OUTPUTS = ("run.png", "estimates.png", "timeseries.csv", "timeseries.parquet", "summary.json")
#: Keys ``run --json`` always carries (later features add keys, never remove these).
RUN_JSON_KEYS = ("controller", "surface", "v0_mps", "v_stop_mps", "seed", "stop_time_s",
                 "stop_distance_m", "mean_decel_mps2", "wheel_lock_s", "wheel_lock_longest_s",
                 "bound_distance_m",
                 "distance_ratio", "friction_utilisation_mean", "controller_step_us_median")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit 2.  It takes no
    abbreviated options: ``--road dry`` would otherwise be read as ``--road-mu dry``
    and refused as a friction scale."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):  # noqa: D401 - argparse's hook
        raise InputError(message)


def _positive_float(name):
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} {text!r} is not a number") from None
        if not math.isfinite(value) or value <= 0:
            raise argparse.ArgumentTypeError(f"{name} {text!r} must be a finite number > 0")
        return value
    return parse


def _nonnegative_float(name):
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} {text!r} is not a number") from None
        if not math.isfinite(value) or value < 0:
            raise argparse.ArgumentTypeError(f"{name} {text!r} must be a finite number >= 0")
        return value
    return parse


def _positive_int(name, minimum=2):
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} {text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{name} {text!r} must be >= {minimum}")
        return value
    return parse


def _particle_count(text):
    """``--particles``: the library's own check (one rule, one message)."""
    value = _positive_int("particle count")(text)
    try:
        check_particle_count(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="dcee-abs", description="Anti-lock braking with DCEE: simulate, "
                     "estimate, compare.")
    parser.add_argument("--version", action="version", version=f"dcee-abs {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    rep = sub.add_parser("reproduce", help="every figure and the table of the paper, from scratch")
    rep.add_argument("--out", metavar="DIR", default="reproduce",
                     help="output directory (default ./reproduce)")
    rep.add_argument("--seeds", type=_positive_int("seed count", 1), default=3,
                     help="seeds per configuration (default 3)")
    rep.add_argument("--quick", action="store_true",
                     help="a small version: one seed, 8 m/s, two sweep speeds")
    rep.add_argument("--workers", type=_positive_int("workers", 1), default=None,
                     help="processes (default: one per core)")

    bench = sub.add_parser("bench", help="controller step time, plant speed, a whole stop")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--actuator", default="ideal",
                       help="the brake of the timed stops (told to DCEE): ideal (default) or "
                            "hydraulic[:tau=S,dead=S,rate=NM_PER_S]")

    sw = sub.add_parser("sweep", help="a Monte Carlo campaign from a TOML file")
    sw.add_argument("campaign", metavar="CAMPAIGN.toml")
    sw.add_argument("--out", metavar="DIR", required=True, help="results directory")
    sw.add_argument("--workers", type=_positive_int("workers", 1), default=None,
                    help="local processes (default: one per core)")
    sw.add_argument("--scheduler", metavar="ADDRESS",
                    help="submit to a Dask distributed scheduler, e.g. tcp://10.0.0.5:8786")
    swr = sub.add_parser("sweep-report", help="summary table and plots of a sweep")
    swr.add_argument("dir", metavar="DIR")

    ty = sub.add_parser("tyre", help="a .tir tyre file: B, C, D, E, peak slip and friction "
                                     "against load")
    ty.add_argument("file", metavar="FILE.tir")
    ty.add_argument("--road-mu", metavar="SCALE", type=_positive_float("road friction scale"),
                    default=1.0, help="LMUX times SCALE (default 1)")
    ty.add_argument("--out", metavar="DIR", help="write tyre.png and tyre.md there")
    ty.add_argument("--json", action="store_true", help="print one JSON object")

    cer = sub.add_parser("certify", help="the UN R13-H Annex 6 anti-lock tests, simulated "
                                         "(SPEC 13), with FMVSS 135's lock rule")
    cer.add_argument("--controller", default="dcee",
                     help=f"brake controller: {', '.join(sorted(CONTROLLERS))} (default dcee)")
    cer.add_argument("--brakes", choices=("front", "all"), default="all",
                     help="the braked wheels (default all, as the tests are made)")
    cer.add_argument("--actuator", metavar="BRAKE", default="ideal",
                     help="ideal (default) or hydraulic[:tau=S,dead=S,rate=NM_PER_S]")
    cer.add_argument("--out", metavar="DIR", help="write report.md, report.html and the plots")
    cer.add_argument("--json", action="store_true",
                     help="print one JSON object (per test its values, epsilon where it "
                          "applies, and pass); the exit status is 0 only if all passed")
    cer.add_argument("--workers", type=_positive_int("workers", 1), default=None,
                     help="processes (default: one per core)")

    run = sub.add_parser("run", help="one straight-line braking manoeuvre")
    run.add_argument("--controller", default="oracle",
                     help=f"brake controller: {', '.join(sorted(CONTROLLERS))} (default oracle)")
    run.add_argument("--surface", "--road", dest="surface", metavar="ROAD", default=None,
                     help="the road: dry, wet, snow, B,C,D,E, or changes such as "
                          "dry->wet@0.5s (time), dry->wet@9m (distance), "
                          "dry->wet@0.5s->snow@1.5s (default dry)")
    run.add_argument("--switch-to", metavar="SURF",
                     help="shorthand: the surface the road changes to (with --switch-at or "
                          "--switch-at-distance)")
    when = run.add_mutually_exclusive_group()
    when.add_argument("--switch-at", metavar="SECONDS", type=_nonnegative_float("switch time"),
                      help="time of the change [s]")
    when.add_argument("--switch-at-distance", metavar="METRES",
                      type=_nonnegative_float("switch distance"),
                      help="distance the front axle travels before the change [m]")
    run.add_argument("--tyre", metavar="FILE.tir",
                     help="a Magic Formula property file (MF 5.2 / PAC2002, MF 6.1 / 6.2) for "
                          "every tyre; the same as --surface tir:FILE.tir*SCALE")
    run.add_argument("--road-mu", metavar="SCALE", type=_positive_float("road friction scale"),
                     default=None, help="with --tyre: LMUX times SCALE (default 1; 0.6 is a "
                                        "common stand-in for wet)")
    run.add_argument("--speed", type=_positive_float("speed"), default=20.0,
                     help="initial speed [m/s] (default 20)")
    run.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    run.add_argument("--fault", metavar="FAULT", action="append", default=[],
                     help="a sensor fault KIND:SIGNAL[:VALUE]@START[+DURATION], for example "
                          "bias:U:+10%%@0, stuck:omega_f@0.3, dropout:all@0.3+0.05 (kinds: "
                          "dropout, nan, zero, stuck, bias, spike, noise); may be repeated")
    run.add_argument("--wheel-sensor", metavar="SENSOR", default="gaussian",
                     help="wheel-speed sensors: gaussian (the paper's, default) or "
                          "toothed[:teeth=N] (a toothed ring, 48 teeth by default)")
    run.add_argument("--no-body-speed", action="store_true",
                     help="no body-speed sensor: U comes from the wheels")
    run.add_argument("--no-fault-handling", action="store_true",
                     help="run the controller without its sensor checks and braking fallback")
    run.add_argument("--actuator", metavar="BRAKE", default="ideal",
                     help="the brake between command and wheel: ideal (default), hydraulic "
                          "(tau 10 ms, dead time 2 ms, 30000 N m/s) or "
                          "hydraulic:tau=S,dead=S,rate=NM_PER_S")
    run.add_argument("--brakes", choices=("front", "all"), default="front",
                     help="the braked wheels: front (the paper's, default) or all four "
                          "(the bound is then the four-wheel one)")
    run.add_argument("--out", metavar="DIR", help="write run.png, the time series and summary.json")
    run.add_argument("--format", choices=("csv", "parquet"), default="csv",
                     help="time-series format with --out (default csv; parquet needs pandas, "
                          "pyarrow)")
    run.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    est = run.add_argument_group("estimator beside the controller")
    est.add_argument("--observer", choices=("rpf",), help="run the regularised particle filter")
    est.add_argument("--particles", type=_particle_count, default=None,
                     help=f"particles of the filter (default {DEFAULT_PARTICLES} for --observer "
                          f"rpf, {DCEE_PARTICLES} in DCEE)")
    est.add_argument("--no-retrogressive", action="store_true",
                     help="switch retrogressive resampling off")
    est.add_argument("--trigger", choices=("innovation", "peak-force"), default=None,
                     help="retrogressive trigger (default innovation; peak-force is the "
                          "paper's Alg. 2 test)")
    dc = run.add_argument_group("DCEE settings (with --controller dcee; --particles, "
                                "--no-retrogressive and --trigger set its inner filter)")
    dc.add_argument("--cost", choices=("squared", "literal"), default=None,
                    help="cost form: (F-F*)^2 + P (default) or the paper's |F-F*| + P")
    dc.add_argument("--actions", metavar="T1,T2,...", default=None,
                    help="torque increments per period [N m], e.g. -400,-100,-25,0,25,100,400")
    dc.add_argument("--M", type=_positive_int("M"), default=None,
                    help="particles drawn for predicted observations (default 40)")
    dc.add_argument("--sigma-f", type=_positive_float("sigma-f"), default=None,
                    help="hypothetical force measurement std [N] (default 250)")
    dc.add_argument("--prior", choices=("paper", "mixed", "world", "low-friction"), default=None,
                    help="the filter's first prior: the paper's (default), mixed (a fifth of "
                         "the particles from SPEC 11's world), the world box "
                         "(docs/robustness.md) or the low-friction prior from the start")
    dc.add_argument("--guard", action=argparse.BooleanOptionalAction, default=None,
                    help="the lock guard between DCEE and the brake (default: on)")
    dc.add_argument("--wide-prior", action=argparse.BooleanOptionalAction, default=None,
                    help="take SPEC 11's world box as prior when the filter is lost or "
                         "the guard saw a peak outside the prior (default: on with the "
                         "front brakes only)")
    dc.add_argument("--low-friction-prior", action=argparse.BooleanOptionalAction,
                    default=None,
                    help="take the low-friction prior (B up to 60 at low D) once the "
                         "filter's estimate of D has been below 0.45 for 0.1 s (default: on "
                         "with the front brakes only; docs/tyres.md)")
    return parser


def _road_from_args(args):
    if args.tyre is not None:
        if args.surface is not None or args.switch_to is not None:
            raise InputError("--tyre sets the whole road: for changes write --surface "
                             f"'tir:{args.tyre}*1->tir:{args.tyre}*0.6@0.5s'")
        return parse_road(f"tir:{args.tyre}*{args.road_mu or 1.0!r}")
    if args.road_mu is not None:
        raise InputError("--road-mu goes with --tyre FILE.tir")
    if args.surface is None:
        args.surface = "dry"
    if args.switch_to is None:
        if args.switch_at is not None or args.switch_at_distance is not None:
            raise InputError("--switch-at/--switch-at-distance need --switch-to SURF")
        return parse_road(args.surface)
    if "->" in args.surface:
        raise InputError(f"--switch-to goes with one --surface, not the road {args.surface!r}: "
                         "write the whole road in --surface")
    first, second = parse_surface(args.surface), parse_surface(args.switch_to)
    if args.switch_at is not None:
        return TimeSwitchRoad(first, second, args.switch_at)
    if args.switch_at_distance is not None:
        return DistanceSwitchRoad(first, second, args.switch_at_distance)
    raise InputError("--switch-to needs --switch-at SECONDS or --switch-at-distance METRES")


def _cmd_run(args) -> int:
    from .io import prepare_out_dir, save_figure, write_json, write_timeseries
    from .simulation import simulate

    controller = make_controller(args.controller, **_controller_settings(args))
    road = _road_from_args(args)
    observer = _observer_from_args(args)
    actuator = parse_actuator(args.actuator)
    sensors = make_sensors(args.wheel_sensor, body_speed=not args.no_body_speed)
    if args.fault:
        sensors = FaultySensors(sensors, args.fault)
    out = prepare_out_dir(args.out) if args.out else None
    if out is not None:                   # an older run's files would sit beside the new ones
        for name in RUN_OUTPUTS:
            (out / name).unlink(missing_ok=True)
    if args.format == "parquet" and out is not None:
        try:
            import pandas  # noqa: F401
            import pyarrow  # noqa: F401
        except ImportError:
            raise InputError("--format parquet needs pandas and pyarrow: "
                             "pip install 'dcee-abs[data]'") from None
    show_progress = not args.json and sys.stderr.isatty()
    progress = _progress_printer(args.speed) if show_progress else None
    result = simulate(controller, road, args.speed, seed=args.seed, observer=observer,
                      actuator=actuator, sensors=sensors, progress=progress,
                      brakes=args.brakes)
    if show_progress:
        sys.stderr.write("\r" + " " * 60 + "\r")
    summary = result.summary()
    if out is not None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        axes = result.plot()
        save_figure(axes[0].figure, out / "run.png")
        plt.close(axes[0].figure)
        written = [out / "run.png"]
        if "estimator" in summary:
            from .plots import plot_estimates
            axes = plot_estimates(result)
            save_figure(axes[0].figure, out / "estimates.png")
            plt.close(axes[0].figure)
            written.append(out / "estimates.png")
        write_timeseries(result, out / f"timeseries.{args.format}", args.format)
        write_json(summary, out / "summary.json")
        written += [out / f"timeseries.{args.format}", out / "summary.json"]
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(_summary_table(summary))
        if "estimator" in summary:
            print(_estimator_table(summary["estimator"]))
        if out is not None:
            print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _cmd_bench(args, argv) -> int:
    import os
    pinned = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    if any(os.environ.get(k) != v for k, v in pinned.items()):
        # Thread pools are sized when numpy loads: start again with one thread each.
        argv = sys.argv[1:] if argv is None else list(argv)
        os.execve(sys.executable, [sys.executable, "-m", "dcee_abs.cli", *argv],
                  {**os.environ, **pinned})
    from .experiments.bench import main as bench_main
    from .vehicle.actuator import parse_actuator
    parse_actuator(args.actuator)           # (a mistake named before the long run)
    return bench_main(as_json=args.json, actuator=args.actuator)


def _cmd_certify(args) -> int:
    from .experiments import certify as cert
    from .io import prepare_out_dir
    if args.controller not in CONTROLLERS:
        raise InputError(f"unknown controller {args.controller!r}: choose from "
                         f"{', '.join(sorted(CONTROLLERS))}")
    actuator = parse_actuator(args.actuator).describe()
    out = prepare_out_dir(args.out) if args.out else None
    if not args.json:
        print(f"certify: {args.controller}, brakes {args.brakes}, {actuator}: the k tests "
              "(ABS off, 8 searches of about 15 short runs), then 19 ABS runs ...",
              file=sys.stderr)
    tests = cert.certify(args.controller, args.brakes, actuator, args.workers)
    passed = all(t["pass"] for t in tests)
    if args.json:
        print(cert.dumps(cert.summary_object(tests, args.controller, args.brakes, actuator)))
    else:
        width = max(len(t["name"]) for t in tests)
        for t in tests:
            vals = ", ".join(f"{k} {cert._fmt(v)}" for k, v in t["values"].items())
            eps = f"epsilon {cert._fmt(t['epsilon'])}, " if "epsilon" in t else ""
            print(f"{'PASS' if t['pass'] else 'FAIL'}  {t['name']:<{width}}  "
                  f"{t['paragraph']}: {eps}{vals}")
        print(f"all passed: {'yes' if passed else 'no'}.  {cert.NOTE_U}")
    if out is not None:
        written = cert.report(tests, args.controller, args.brakes, actuator, out)
        if not args.json:
            print("wrote " + ", ".join(str(p) for p in written if p.suffix != ".png")
                  + f" and {sum(p.suffix == '.png' for p in written)} plots")
    return 0 if passed else 1


def _cmd_sweep(args) -> int:
    import os

    from .experiments.sweep import load_campaign, run_campaign
    from .io import prepare_out_dir

    campaign = load_campaign(args.campaign)
    if campaign.duplicates:
        print(f"dcee-abs: warning: {campaign.duplicates} cell(s) of {args.campaign} are listed "
              "twice; each runs once", file=sys.stderr)
    out = prepare_out_dir(args.out)
    if args.scheduler and args.workers:
        raise InputError("--workers is for local runs; the Dask cluster has its own")
    path = run_campaign(campaign, out, workers=args.workers or os.cpu_count() or 1,
                        scheduler=args.scheduler)
    import pandas as pd
    frame = pd.read_parquet(path)
    failed = int((frame["error"].fillna("") != "").sum()) if "error" in frame else 0
    print(f"wrote {path} ({len(frame)} runs of {len(campaign.cells)}"
          + (f", {failed} failed: see dcee-abs sweep-report" if failed else "")
          + f"); summary: dcee-abs sweep-report {out}")
    return 1 if failed or len(frame) != len(campaign.cells) else 0


def _cmd_tyre(args) -> int:
    from .road.tir import TirSurface, read_tir, tyre_table
    from .experiments.common import table
    surface = TirSurface(read_tir(args.file), args.road_mu)
    rows = tyre_table(surface)
    if args.json:
        print(json.dumps({"file": args.file, "format": surface.tyre.format,
                          "fnomin_N": surface.tyre.fnomin, "road_mu": args.road_mu,
                          "unloaded_radius_m": surface.tyre.unloaded_radius, "loads": rows},
                         allow_nan=False))
    else:
        t = surface.tyre
        head = (f"{t.path}: {t.format}, FNOMIN {t.fnomin:g} N, LFZO "
                f"{t.coefficients['LFZO']:g}, LMUX {t.coefficients['LMUX']:g} x {args.road_mu:g}"
                + (f", unloaded radius {t.unloaded_radius:g} m" if t.unloaded_radius else ""))
        text = table(["Fz N", "B", "C", "D (mux)", "E", "peak slip", "peak friction"],
                     [[f"{r['Fz_N']:.0f}", f"{r['B']:.3f}", f"{r['C']:.4f}", f"{r['D']:.4f}",
                       f"{r['E']:.4f}", f"{r['peak_slip']:.4f}", f"{r['peak_friction']:.4f}"]
                      for r in rows])
        print(head)
        print(text)
    if args.out:
        from .io import prepare_out_dir, save_figure
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from .plots import plot_tyre
        out = prepare_out_dir(args.out)
        fig = plot_tyre(surface, rows)
        save_figure(fig, out / "tyre.png")
        plt.close(fig)
        if not args.json:
            (out / "tyre.md").write_text(head + "\n\n" + text + "\n")
            print(f"wrote {out / 'tyre.png'}, {out / 'tyre.md'}")
    return 0


def _cmd_reproduce(args) -> int:
    from .experiments.reproduce import Plan, default_workers, reproduce
    from .io import prepare_out_dir

    out = prepare_out_dir(args.out)
    plan = Plan.quick() if args.quick else Plan.full(args.seeds)
    written = reproduce(out, plan, args.workers or default_workers(),
                        log=lambda msg: print(msg, file=sys.stderr))
    print(f"wrote {len(written)} files to {out}: open {out / 'report.html'}")
    print((out / "table.md").read_text())
    return 0


def _controller_settings(args) -> dict:
    dcee_only = {"cost": args.cost, "actions": args.actions, "M": args.M,
                 "sigma_f": args.sigma_f, "prior": args.prior, "guard": args.guard,
                 "wide_prior": args.wide_prior, "low_friction_prior": args.low_friction_prior}
    handling = {}
    if args.no_fault_handling:
        if args.controller not in ("dcee", "csp", "bisection"):
            raise InputError(f"--no-fault-handling: the {args.controller} controller has no "
                             "fault handling (dcee, csp and bisection have)")
        handling = {"fault_handling": False}
    if args.controller != "dcee":
        given = [k for k, v in dcee_only.items() if v is not None]
        if given:
            raise InputError(f"--{given[0].replace('_', '-')} is a DCEE setting: "
                             "use it with --controller dcee")
        return handling
    out = {**handling, **{k: v for k, v in dcee_only.items() if v is not None}}
    if args.actions is not None:
        try:
            out["actions"] = tuple(float(a) for a in args.actions.split(","))
        except ValueError:
            raise InputError(f"--actions {args.actions!r} is not a list of numbers") from None
        if len(out["actions"]) < 2 or not all(math.isfinite(a) for a in out["actions"]):
            raise InputError(f"--actions {args.actions!r} needs two or more finite numbers")
    if args.observer is None:
        if args.particles is not None:
            out["particles"] = args.particles
        if args.no_retrogressive and args.trigger is not None:
            raise InputError("--no-retrogressive and --trigger contradict each other")
        if args.no_retrogressive:
            out["retrogressive"] = False
        if args.trigger is not None:
            out["trigger"] = args.trigger
    return out


def _observer_from_args(args):
    if args.observer is None:
        if args.controller == "dcee":
            return None            # the filter options went to DCEE's own filter
        if args.particles is not None or args.no_retrogressive or args.trigger is not None:
            raise InputError("--particles/--no-retrogressive/--trigger need --observer rpf")
        return None
    from .estimation import RegularizedParticleFilter
    if args.no_retrogressive and args.trigger is not None:
        raise InputError("--no-retrogressive and --trigger contradict each other")
    trigger = None if args.no_retrogressive else (args.trigger or DEFAULT_TRIGGER)
    return RegularizedParticleFilter(n=args.particles or DEFAULT_PARTICLES, trigger=trigger)


def _estimator_table(e) -> str:
    rows = [
        ("state error, step 13", f"{100 * e['state_rel_error_step13']:.2f} % (largest of U, "
                                 "omega_f, omega_r)"),
        ("D error, final", f"{100 * e['D_rel_error_final']:.1f} %"),
        ("theta final", "B %.2f  C %.3f  D %.3f  E %.2f" % tuple(e["theta_final"])),
        ("resets", f"{e['resets']} (missing measurements {e['missing']})"),
        ("filter step", f"{e['estimator_step_us_median']:.0f} us median, "
                        f"{e['estimator_step_us_p99']:.0f} us p99"),
    ]
    if "reconverge_time_s" in e:
        rt = e["reconverge_time_s"]
        rows.append(("D re-converged", "never" if rt is None else f"{rt:.3f} s after the change"))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def _progress_printer(v0):
    def show(t, U):
        done = min(max((v0 - U) / v0, 0.0), 1.0)
        sys.stderr.write(f"\rbraking: t = {t:6.3f} s, U = {U:6.2f} m/s [{'#' * int(30 * done):<30}]")
        sys.stderr.flush()
    return show


def _fmt(value, spec):
    return "n/a" if value is None else format(value, spec)


def _fault_text(f: dict) -> str:
    if f["declared_at_s"] is None:
        return f"nothing declared ({f['outliers']} readings dropped)"
    bad = [f"{sig} {f['status_' + sig]}" for sig in ("U", "omega_f", "omega_r")
           if f["status_" + sig] not in ("ok", "absent")]
    return (f"declared at {f['declared_at_s']:.3f} s ({', '.join(bad) or 'cleared since'}); "
            f"fallback braking {f['fallback_s']:.2f} s")


def _summary_table(s) -> str:
    rows = [
        ("controller", s["controller"]),
        ("surface", s["surface"]),
        ("initial speed", f"{s['v0_mps']:g} m/s (seed {s['seed']})"),
        ("brake", s.get("actuator", "ideal")
         + (", all four wheels" if s.get("brakes", "front") == "all" else "")),
        *([("sensors", s["sensors"])] if s.get("sensors", "gaussian") != "gaussian" else []),
        *([("sensor faults", s["faults"])] if s.get("faults") else []),
        *([("fault handling", _fault_text(s["fault_handling"]))]
          if s.get("fault_handling") else []),
        ("stopped", "yes" if s["stopped"] else f"no, not by t_max = {s['t_max_s']:.1f} s"),
        ("stop time", f"{_fmt(s['stop_time_s'], '.3f')} s  (bound {s['bound_time_s']:.3f} s)"),
        ("stop distance", f"{_fmt(s['stop_distance_m'], '.2f')} m  "
                          f"(bound {s['bound_distance_m']:.2f} m)"),
        ("distance / bound", _fmt(s["distance_ratio"], ".4f")),
        ("mean deceleration", f"{_fmt(s['mean_decel_mps2'], '.3f')} m/s^2"),
        ("front slip peak/mean", f"{s['peak_abs_slip']:.3f} / {s['mean_abs_slip']:.3f}"),
        ("wheel lock", f"{s['wheel_lock_s']:.3f} s in all, longest "
                       f"{s['wheel_lock_longest_s']:.3f} s above 15 km/h"),
        ("friction utilisation", f"{s['friction_utilisation_mean']:.3f}"),
        ("controller step", f"{s['controller_step_us_median']:.1f} us median, "
                            f"{s['controller_step_us_p99']:.1f} us p99"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def _say_if_compiling(command: str):
    """A first run compiles the numerical kernels: say so, and how it goes, rather
    than sit silent.  Returns a context manager that reports the compilation
    (for the commands that compile in this process) or does nothing."""
    from .numerics import CompileProgress, kernels_cached
    if command in ("run", "reproduce", "sweep", "tyre") and not kernels_cached():
        print("dcee-abs: compiling the numerical kernels, once after installing (about "
              "15 s on 2 cores; later runs load them at once) ...", file=sys.stderr, flush=True)
        if command in ("run", "tyre"):       # the others compile in their worker processes
            return CompileProgress(sys.stderr)
    return contextlib.nullcontext()


def _dispatch(args, argv) -> int:
    if args.command == "run":
        return _cmd_run(args)
    if args.command == "reproduce":
        return _cmd_reproduce(args)
    if args.command == "sweep":
        return _cmd_sweep(args)
    if args.command == "bench":
        return _cmd_bench(args, argv)
    if args.command == "tyre":
        return _cmd_tyre(args)
    if args.command == "certify":
        return _cmd_certify(args)
    if args.command == "sweep-report":
        from .experiments.sweep import sweep_report
        written = sweep_report(args.dir)
        print("wrote " + ", ".join(str(p) for p in written))
        return 0
    return 1


def main(argv=None) -> int:
    """Entry point of ``dcee-abs``; returns the exit status."""
    try:
        args = _build_parser().parse_args(argv)
        with _say_if_compiling(args.command):
            return _dispatch(args, argv)
    except InputError as exc:
        print(f"dcee-abs: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dcee-abs: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:              # the reader went away (| head): stop quietly
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
