"""Sensors and brakes as in a car, and their faults: the fault matrix (SPEC 12).

``python -m dcee_abs.experiments.reliability --out docs/results/reliability.md``
brakes every controller from 20 m/s over ``--seeds`` seeds: with each single
fault of :data:`FAULTS` (ideal brake) on dry, wet and snow, and fault-free on
dry, wet, snow and dry->wet with the ideal brake, the hydraulic preset, toothed
wheel-speed sensors (48 teeth) with either brake, and without a body-speed
sensor.  Each run is set beside the fault-free run of the same controller,
road and seed with the ideal brake; the worst seed counts.  The controllers
have their fault handling (``control/fault_handling.py``) unless the label says
``-fh`` (DCEE without it: the state before it was built); DCEE is told of the
brake (its default) unless the label says ``-untold``; ``dcee-windows`` is DCEE
weighing each particle by its own mean over a toothed ring's interval
(``ring_windows``), run only where that differs: with toothed rings.

:func:`short_matrix` is the few rows that ``dcee-abs reproduce`` prints.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from .. import jaguar_xj, simulate
from ..metrics import brake_bound
from ..road import parse_road
from ..faults import FaultySensors, parse_fault
from ..sensors import SpeedSensors, ToothedWheelSensors
from .robustness import VARIANTS as STUDY_LABELS
from .common import check_labels, labelled_controller, run_parallel, study_parser, table, workers_text, write_lines

#: The faults of the matrix: the issue's examples, a 10 % bias on each signal,
#: and the front wheel speed lost for good.
FAULTS = ("bias:U:+10%@0", "bias:omega_f:+10%@0", "bias:omega_r:+10%@0", "stuck:omega_f@0.3",
          "stuck:U@0.3", "dropout:all@0.3+0.05", "dropout:all@0.3", "spike:omega_f:10sigma@0.4",
          "noise:all:x10@0", "zero:omega_r@0.3", "zero:omega_f@0.3", "nan:U@0.3+0.2")
CONTROLLERS = ("oracle", "csp", "bisection", "rule", "dcee", "dcee-untold", "dcee-fh")
#: The case of a car without a body-speed sensor (production cars, SPEC 12).
NO_BODY_SPEED = "no body-speed sensor"
#: The case of toothed wheel-speed sensors (48 teeth) instead of the Gaussian ones.
TOOTHED = "toothed wheel sensors"
FAULT_ROADS = ("dry", "wet", "snow")
CLEAN_ROADS = ("dry", "wet", "snow", "dry->wet@0.5s")
#: Fault-free cases: (sensor case, brake).
CLEAN_CASES = ((None, "ideal"), (None, "hydraulic"), (TOOTHED, "ideal"), (TOOTHED, "hydraulic"),
               (NO_BODY_SPEED, "ideal"))

#: Controllers of the study by label: a registered name and its settings.  Every label
#: of the robustness study (``dcee+edge``, ``dcee+wide-e1``, ``dcee+ceiling``, ...,
#: written once there), and the fault matrix's own.
VARIANTS = {**STUDY_LABELS,
            "dcee-untold": ("dcee", {"model_actuator": False}),
            "dcee-fh": ("dcee", {"fault_handling": False}),
            "dcee-windows": ("dcee", {"ring_windows": True}),
            # (0.9.19: the low-speed ceiling never; from 0.9.19 to 0.9.20 on by default
            # only with a lagging told brake or toothed rings, since on always)
            "dcee-ceiling": ("dcee", {"low_speed_ceiling": False})}
#: Fault-free cases of the variants that differ from DCEE in some cases only (with
#: the fault-free ideal runs they are set beside); no fault runs for them.
ONLY_CASES = {"dcee-untold": ((None, "ideal"), (None, "hydraulic"), (TOOTHED, "hydraulic")),
              "dcee-windows": ((None, "ideal"), (TOOTHED, "ideal"), (TOOTHED, "hydraulic"))}


def _sensors(fault):
    if fault == NO_BODY_SPEED:
        return SpeedSensors(body_speed=False)
    if fault == TOOTHED:
        return ToothedWheelSensors()
    return None if fault is None else FaultySensors(SpeedSensors(), [fault])


def _one(job):
    controller, road, seed, fault, actuator = job
    r = simulate(labelled_controller(controller, VARIANTS), road, 20.0, seed=seed,
                 sensors=_sensors(fault), actuator=actuator)
    m, s = r.metrics, r.signals
    bound = _brake_bound(road, actuator, r.settings["v_stop_mps"])
    declared = s.get("ctrl_fault_declared")
    first = (float(s["time"][int(np.argmax(declared > 0))])
             if declared is not None and declared.max() > 0 else None)
    fallback = s.get("ctrl_fallback")
    return {"stopped": m.stopped, "distance": m.stop_distance_m if m.stopped else None,
            "ratio": m.distance_ratio if m.stopped else None,
            "brake_ratio": m.stop_distance_m / bound if m.stopped else None,
            "longest": m.wheel_lock_longest_s,
            "declared": first, "handled": declared is not None,
            "fallback_s": float(fallback.sum() * r.settings["dt_s"]) if fallback is not None
            else 0.0}


@lru_cache(maxsize=None)
def _brake_bound(road: str, actuator: str, v_stop: float) -> float:
    """The brake's bound of the stop from 20 m/s [m] (:func:`~dcee_abs.metrics.brake_bound`)."""
    return brake_bound(parse_road(road), 20.0, v_stop, jaguar_xj(), actuator).distance


def jobs_for(controllers, seeds):
    """Every run of the matrix, ``(controller, road, seed, case, brake)``."""
    jobs = []
    for c in controllers:
        clean = ONLY_CASES.get(c, CLEAN_CASES)
        jobs += [(c, road, seed, case, act) for case, act in clean
                 for road in CLEAN_ROADS for seed in seeds]
        if c not in ONLY_CASES:              # (their fault runs would be DCEE's)
            jobs += [(c, road, seed, f, "ideal") for f in FAULTS
                     for road in FAULT_ROADS for seed in seeds]
    return jobs


def rows_of(got, controllers, seeds):
    """One row per controller and case: the worst over roads and seeds."""
    rows = []
    for c in controllers:
        for case, act in (*CLEAN_CASES, *((f, "ideal") for f in FAULTS)):
            runs = [(j, res) for j, res in got.items()
                    if j[0] == c and j[3] == case and j[4] == act]
            if not runs:
                continue
            clean = {j: got[(c, j[1], j[2], None, "ideal")] for j, _ in runs}
            stopped = sum(res["stopped"] for _, res in runs)
            ratios = [res["ratio"] for _, res in runs if res["stopped"]]
            brake_ratios = [res["brake_ratio"] for _, res in runs if res["stopped"]]
            over = [res["distance"] / clean[j]["distance"] for j, res in runs
                    if res["stopped"] and clean[j]["stopped"]]
            handled = all(res["handled"] for _, res in runs)
            times = [res["declared"] for _, res in runs if res["declared"] is not None]
            if not handled:
                declared = "-"
            elif case in FAULTS:            # how soon after the fault began, the latest
                late = [t - parse_fault(case).start for t in times]
                declared = f"{len(times)}/{len(runs)}" + (f", worst {max(late):.3f} s"
                                                           if late else "")
            else:                            # declared with nothing wrong: false alarms
                declared = f"{len(times)}/{len(runs)}"
            roads = sorted({j[1] for j, _ in runs}, key=CLEAN_ROADS.index)
            rows.append([c, case or "none", act, ", ".join(roads).replace("@0.5s", ""),
                         f"{stopped}/{len(runs)}",
                         f"{max(ratios):.3f}" if ratios else "-",
                         f"{max(brake_ratios):.3f}" if act != "ideal" and brake_ratios else "-",
                         ("-" if case is None and act == "ideal" else
                          f"{max(over):.3f}" if over else "-"),
                         f"{max(res['longest'] for _, res in runs):.3f}", declared,
                         f"{max(res['fallback_s'] for _, res in runs):.2f}" if handled else "-"])
    return rows


HEADER = ["controller", "fault or case", "brake", "roads", "stopped", "worst ratio to bound",
          "worst ratio to the brake's bound", "worst over fault-free", "longest lock s",
          "declared (after the fault)", "longest fallback s"]


def main(argv=None) -> int:
    ap = study_parser(__doc__, CONTROLLERS)
    ap.add_argument("--case", default=None,
                    help="only this case (as in the table, for example 'toothed wheel "
                         "sensors'), with the fault-free ideal runs it is compared with")
    ap.add_argument("--brake", default=None, choices=("ideal", "hydraulic"),
                    help="only the rows with this brake, with the fault-free ideal runs "
                         "they are compared with")
    args = ap.parse_args(argv)
    check_labels(ap, args.controllers, VARIANTS)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)     # before the long part
    seeds = range(args.seeds)
    jobs = jobs_for(args.controllers, seeds)
    if args.case is not None:
        jobs = [j for j in jobs if j[3] == args.case or (j[3] is None and j[4] == "ideal")]
        if not any(j[3] == args.case for j in jobs):
            ap.error(f"no case {args.case!r} in the matrix")
    if args.brake is not None:
        jobs = [j for j in jobs if j[4] == args.brake or (j[3] is None and j[4] == "ideal")]
        if not any(j[4] == args.brake for j in jobs):
            ap.error(f"no rows with the {args.brake} brake"
                     + (f" in case {args.case!r}" if args.case else ""))
    results, wall = run_parallel(_one, jobs, args.workers)
    got = {job: res for job, res in results}
    lines = [f"# The fault matrix (generated by `python -m dcee_abs.experiments.reliability "
             f"--seeds {args.seeds} --controllers {' '.join(args.controllers)}"
             + (f" --case '{args.case}'" if args.case else "")
             + (f" --brake {args.brake}" if args.brake else "") + "`)", "",
             f"{len(jobs)} runs, {wall:.0f} s on {workers_text(args.workers)}, from 20 m/s, seeds "
             f"0..{args.seeds - 1}. Ratio: stop distance over the analytic bound. The "
             "brake's bound: the analytic bound with the brake's torque rising at its rate "
             "after its dead time (`metrics.brake_bound`; what no controller of that brake "
             "can beat), for the hydraulic rows. Over "
             "fault-free: the distance over the same controller's fault-free run (ideal "
             "brake) on the same road and seed. Longest lock: the longest continuous front "
             "lock above 15 km/h. Declared: for a fault, in how many runs the fault handling "
             "declared a fault and the latest it did so after the fault began; for a "
             "fault-free case, in how many runs it declared one (a false alarm). Longest "
             "fallback: the longest time any run braked on the handler's fallback. The worst "
             "of the roads and seeds is shown; `-fh`: without fault handling; `-untold`: DCEE "
             "not told of the brake; `dcee-windows`: DCEE weighing toothed-ring readings as "
             "each particle's interval means (`ring_windows`).", ""]
    lines += [table(HEADER, rows_of(got, args.controllers, seeds)), ""]
    write_lines(args.out, lines)
    return 0


#: The rows of the fault matrix in the ``reproduce`` report: DCEE, one seed, dry.
SHORT_FAULTS = ("bias:U:+10%@0", "stuck:omega_f@0.3", "dropout:all@0.3", "noise:all:x10@0")


def short_jobs():
    """The runs of the short matrix (DCEE on dry, seed 0)."""
    return ([("dcee", "dry", 0, None, "ideal"), ("dcee", "dry", 0, None, "hydraulic"),
             ("dcee", "dry", 0, TOOTHED, "ideal")]
            + [("dcee", "dry", 0, f, "ideal") for f in SHORT_FAULTS])


def short_matrix(results) -> list[str]:
    """Markdown lines of the short matrix from ``{job: _one(job)}``."""
    rows = [r[:3] + r[4:] for r in rows_of(results, ["dcee"], [0])]
    return [table([h for i, h in enumerate(HEADER) if i != 3], rows)]


run_one = _one

if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
