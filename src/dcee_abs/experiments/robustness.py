"""DCEE on every road (SPEC 11): the world campaign of the robustness issue.

``python -m dcee_abs.experiments.robustness --out docs/results/robustness.md``
brakes DCEE, the oracle, CSP and Bisection on ``--world`` surfaces drawn from
:data:`~dcee_abs.road.surfaces.WORLD` (seed 1) from 20 m/s, ``--ice`` ice-like
surfaces (:data:`~dcee_abs.road.surfaces.ICE`, seed 2) from 10, 20 and 30 m/s,
and the changes dry->ice, ice->dry, wet->ice, snow->dry in time and in
distance, each over ``--seeds`` seeds.  Every controller's distance is set
beside the oracle's on the same road and seed; the worst run counts.  With
``--controllers dcee`` only DCEE and the oracle run (a quicker look);
``dcee`` is DCEE at its defaults (since 0.9.0 with the lock guard,
:class:`~dcee_abs.control.safety.LockGuard`, and the wide prior);
``dcee-paper`` is the paper's controller, ``dcee+held`` DCEE with the held peak
(``held_peak``, 0.9.12), ``dcee+dfloor0.5`` DCEE with the D jitter floors halved
(0.9.13), ``dcee+settle`` halved only once the belief has settled (0.9.14, the
defaults since 0.9.15), ``dcee-settle`` the defaults before (:data:`VARIANTS` has
the others).
``--groups`` runs only some of the road groups (``world``, ``ice``, ``change``,
``paper``); ``--actuator`` brakes every run through another brake than the paper's
ideal one (``hydraulic``: SPEC 12's preset), of which every controller is told.
Plots of each controller's ratio against C, D and the peak slip go beside the file
(:func:`~dcee_abs.experiments.where.plot`), and so does every run, one row each
(``.runs.csv``: the surface's B, C, D, E and peak slip where the road is one
surface); :mod:`~dcee_abs.experiments.where` tables a runs file by bands of the
curve.  Each run is written to ``<out>.journal.jsonl`` as it finishes: a
study stopped half way (Ctrl-C, a killed session) goes on with the same command;
the journal is removed once the report is written.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

import numpy as np

from .. import InputError, simulate
from ..vehicle.actuator import parse_actuator
from ..metrics import FMVSS_LOCK_TIME
from ..road import ICE, WORLD, parse_road
from ..estimation.prior import (MIXED_PRIOR, WORLD_PRIOR, WORLD_PRIOR_E1, MixturePrior,
                                UniformPrior)
from ..control.dcee import (DEFAULT_RELATIVE_ROUGHENING, DEFAULT_ROUGHENING,
                           DEFAULT_SETTLE_TIME, DEFAULT_SETTLED_RELATIVE_ROUGHENING,
                           DEFAULT_SETTLED_ROUGHENING, HELD_PEAK_TIME, PAPER_SETTINGS as _OFF)
from ..control.safety import LockGuard, SlipSeeker
from . import where
from .common import Journal, check_labels, labelled_controller, run_parallel, table, workers_text, write_lines

#: The ice surface of the changing roads (peak friction 0.1).
ICE_TEXT = "12,1.5,0.1,0.5"
CHANGES = tuple(f"{a}->{b}@{at}" for a, b in (("dry", ICE_TEXT), (ICE_TEXT, "dry"),
                                             ("wet", ICE_TEXT), ("snow", "dry"))
                for at in ("1s", "15m"))


#: The road groups of the campaign, in the report's order.
GROUPS = ("world", "ice", "change", "paper")


def roads(n_world: int, n_ice: int, groups=GROUPS) -> list[tuple[str, str, float]]:
    """``(group, road, v0)`` of the campaign, of the ``groups`` named."""
    return [r for r in _all_roads(n_world, n_ice) if r[0] in groups]


def _all_roads(n_world: int, n_ice: int) -> list[tuple[str, str, float]]:
    out = [("world", s.name, 20.0) for s in WORLD.sample(n_world, np.random.default_rng(1))
           ] if n_world else []
    for s in ICE.sample(n_ice, np.random.default_rng(2)) if n_ice else ():
        out += [("ice", s.name, v0) for v0 in (10.0, 20.0, 30.0)]
    out += [("change", r, 20.0) for r in CHANGES]
    out += [("paper", r, 20.0) for r in ("dry", "wet", "snow", "dry->wet@0.5s")]
    return out


def _scaled(values, i, factor):
    """``values`` with its ``i``-th entry times ``factor``."""
    return tuple(v * factor if k == i else v for k, v in enumerate(values))


#: Controllers of the study by label: a registered name and its settings.  Each
#: variant names its guard and wide prior, so that a label means what it meant before
#: 0.9.0 made both DCEE's defaults (``dcee`` was ``dcee+wide+guard`` until 0.9.17; since
#: 0.9.18 it is ``dcee+wide-e1``, and ``dcee+wide+guard`` keeps the wide prior of E to 2).
VARIANTS = {"dcee-paper": ("dcee", dict(_OFF)),
            "dcee+guard": ("dcee", {**_OFF, "guard": True}),
            "dcee+wide": ("dcee", {**_OFF, "wide_prior": True}),
            "dcee+wide+guard": ("dcee", {"wide_prior": True, "guard": True}),
            "dcee@world": ("dcee", {**_OFF, "prior": WORLD_PRIOR}),
            "dcee+held": ("dcee", {"held_peak": HELD_PEAK_TIME}),
            # (0.9.17: the filter keeps only curves that brake up to a locked wheel)
            "dcee+sign": ("dcee", {"keep_force_sign": True}),
            # (0.9.17: the wide prior's E to 1, SPEC 11's world, instead of the paper's 2)
            "dcee+wide-e1": ("dcee", {"wide_prior": WORLD_PRIOR_E1}),
            # (0.9.19: the low-speed ceiling with the paper's brake and sensors too; the
            # default since 0.9.20, so the same controller as dcee)
            "dcee+ceiling": ("dcee", {"low_speed_ceiling": True}),
            # (0.9.20: a ceiling at every speed, 1.05 of the believed peak's torque, in
            # place of 0.98 below 6.5 m/s; by hand on the sharp curves, docs/robustness.md)
            "dcee+cap1.05": ("dcee", {"low_speed_ceiling": (1.05, math.inf)}),
            # (0.9.21: the collapse ceiling is the default; this is 0.9.20's controller)
            "dcee-collapse": ("dcee", {"collapse_ceiling": False}),
            # (0.9.22: the guard raises its release slip past a curve's peak beyond it;
            # this is 0.9.21's controller; one guard for the process, reset by each run)
            "dcee-raise": ("dcee", {"guard": LockGuard(release_raise=None)}),
            # (0.9.23, opt-in: a belief held at the low-friction prior's sharp corner
            # takes the wide prior; the default since 0.9.24, so the same controller as
            # dcee, and dcee-edge is 0.9.23's)
            "dcee+edge": ("dcee", {"edge_widen": True}),
            "dcee-edge": ("dcee", {"edge_widen": False}),
            # 0.9.24's controller: the wide prior only after four resets in a second
            "dcee-start": ("dcee", {"start_widen": False}),
            # (0.9.26, opt-in: the guard's fallback seeks the peak, docs/reliability.md)
            "dcee+seek": ("dcee", {"guard": LockGuard(fallback_seek=SlipSeeker())}),
            # (0.9.13: the D jitter floors halved, absolute 0.01 -> 0.005, relative
            # 1.5 % -> 0.75 %; docs/robustness.md)
            "dcee+dfloor0.5": ("dcee", {"roughening": _scaled(DEFAULT_ROUGHENING, 5, 0.5),
                                        "relative_roughening":
                                            _scaled(DEFAULT_RELATIVE_ROUGHENING, 5, 0.5)}),
            # (0.9.14: halved only once the belief has settled, 0.5 s after the start,
            # a reset or being lost; the defaults since 0.9.15, and ``dcee-settle``
            # the defaults of 0.9.11 to 0.9.14, halved never)
            "dcee+settle": ("dcee", {"settled_roughening": DEFAULT_SETTLED_ROUGHENING,
                                     "settled_relative_roughening":
                                         DEFAULT_SETTLED_RELATIVE_ROUGHENING,
                                     "settle_time": DEFAULT_SETTLE_TIME}),
            "dcee-settle": ("dcee", {"settle_time": None}),
            "dcee+mix+guard": ("dcee", {**_OFF, "prior": MIXED_PRIOR, "guard": True}),
            "dcee+mix0.1+guard": ("dcee", {**_OFF, "guard": True,
                                           "prior": MixturePrior((UniformPrior(), WORLD_PRIOR),
                                                                 (0.9, 0.1))})}


def _what_ran(args) -> str:
    """The road groups of a study in words, only those it ran."""
    parts = {"world": f"{args.world} world surfaces from 20 m/s" if args.world else "",
             "ice": f"{args.ice} ice-like ones from 10, 20 and 30 m/s" if args.ice else "",
             "change": f"{len(CHANGES)} changes (ice = {ICE_TEXT})",
             "paper": "the paper's four roads"}
    return ", ".join(parts[g] for g in GROUPS if g in args.groups and parts[g])


def _controller(label: str):
    return labelled_controller(label, VARIANTS)


def _one(job):
    controller, (group, road, v0), seed, *brake = job        # (the brake: not ideal)
    r = simulate(_controller(controller), parse_road(road), v0, seed=seed,
                 actuator=brake[0] if brake else None)
    m = r.metrics
    return {"distance": m.stop_distance_m if m.stopped else None, "ratio": m.distance_ratio,
            "longest": m.wheel_lock_longest_s, "lock": m.wheel_lock_s, "stopped": m.stopped,
            "released": float(np.mean(r["torque"][10:] == 0.0)) if r["torque"].size > 10 else 0}


def _bound_cell(res: list[dict]) -> str:
    ratios = [r["ratio"] for r in res if r["stopped"]]
    stopped = "" if len(ratios) == len(res) else f", {len(ratios)}/{len(res)} stopped"
    return (f"{np.mean(ratios):.4f} / {max(ratios):.4f}" if ratios else "none stopped") + (
        f", lock {max(r['longest'] for r in res):.3f} s{stopped}")


def _pct(x, q):
    return float(np.percentile(x, q)) if len(x) else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--world", type=int, default=200)
    ap.add_argument("--ice", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--controllers", nargs="+", default=["dcee", "csp", "bisection"])
    ap.add_argument("--groups", nargs="+", choices=GROUPS, default=list(GROUPS))
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--actuator", default="ideal",
                    help="the brake of every run (ideal, the default, or hydraulic[:tau=S,"
                         "dead=S,rate=NM_PER_S]); every controller is told of it")
    args = ap.parse_args(argv)
    check_labels(ap, args.controllers, VARIANTS)
    try:
        args.actuator = parse_actuator(args.actuator).describe()
    except InputError as e:
        ap.error(f"--actuator: {e}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)     # before the long part
    rs = roads(args.world, args.ice, args.groups)
    if not rs:
        ap.error(f"no roads: --world {args.world} --ice {args.ice} --groups "
                 f"{' '.join(args.groups)}")
    names = ["oracle", *args.controllers]
    brake = () if args.actuator == "ideal" else (args.actuator,)   # (ideal: 0.9.26's jobs)
    jobs = [(c, road, seed, *brake) for road in rs for seed in range(args.seeds) for c in names]
    try:
        journal = Journal(Path(args.out).with_suffix(".journal.jsonl"), "robustness", jobs)
    except InputError as e:
        ap.exit(2, f"error: {e}\n")
    resumed = len(journal.results)
    try:
        results, wall = run_parallel(_one, jobs, args.workers, journal)
    except KeyboardInterrupt:
        journal.close(remove=False)
        print(f"interrupted: {len(journal.results) + journal.written} of {len(jobs)} runs kept "
              f"in {journal.path}; the same command goes on from there", file=sys.stderr)
        return 130
    got = {(job[0], job[1], job[2]): res for job, res in results}
    lines = [f"# DCEE on every road (generated by `python -m dcee_abs.experiments.robustness"
             f" --world {args.world} --ice {args.ice} --seeds {args.seeds} --controllers "
             f"{' '.join(args.controllers)}"
             + ("" if tuple(args.groups) == GROUPS else f" --groups {' '.join(args.groups)}")
             + ("" if args.actuator == "ideal" else f" --actuator {args.actuator}")
             + "`)", "",
             f"{len(jobs)} runs, {wall:.0f} s on {workers_text(args.workers)}"
             + (f" ({resumed} of them from the journal of an earlier start, their time not "
                "counted)" if resumed else "") + f": {_what_ran(args)}; seeds "
             f"0..{args.seeds - 1}; the brake: {args.actuator}. Over the oracle: stop distance "
             "over the oracle's on the same road and seed. Longest lock: the longest "
             "continuous front lock above 15 km/h (FMVSS 135 allows 0.1 s).", ""]
    rows = []
    for c in args.controllers:
        for group in ("world", "ice", "change", "paper", "all"):
            sel = [(road, seed) for road in rs for seed in range(args.seeds)
                   if group == "all" or road[0] == group]
            if not sel:
                continue
            over, longest, stopped = [], [], 0
            for road, seed in sel:
                res, ora = got[(c, road, seed)], got[("oracle", road, seed)]
                stopped += res["stopped"]
                longest.append(res["longest"])
                if res["stopped"] and ora["stopped"]:
                    over.append(res["distance"] / ora["distance"])
            rows.append([c, group, len(sel), f"{stopped}/{len(sel)}",
                         f"{_pct(over, 50):.4f}", f"{_pct(over, 95):.4f}",
                         f"{max(over):.4f}" if over else "-",
                         f"{max(longest):.3f}", sum(x > FMVSS_LOCK_TIME for x in longest)])
    lines += [table(["controller", "roads", "runs", "stopped", "over oracle median", "p95",
                     "worst", "longest lock s, worst", "runs with lock > 0.1 s"], rows), ""]
    paper = [road for road in rs if road[0] == "paper"]
    lines += ["The paper's roads: distance over the physical bound (the issue's measure), "
              f"mean / worst over the {args.seeds} seeds, longest lock:", "",
              table(["road", *args.controllers],
                    [[road[1], *(_bound_cell([got[(c, road, seed)] for seed in range(args.seeds)])
                                 for c in args.controllers)] for road in paper]), ""] if paper else []
    # the DCEE label studied in depth: the last one named (CSP or Bisection may follow it)
    studied = next((c for c in reversed(args.controllers) if c.startswith("dcee")), None)
    worst = sorted(((got[(studied, road, seed)], road, seed) for road in rs
                    for seed in range(args.seeds)) if studied else (),
                   key=lambda x: -(x[0]["longest"] * 10 + (x[0]["distance"] or 1e9)
                                   / max(got[("oracle", x[1], x[2])]["distance"] or 1, 1e-9)))
    lines += unstopped_lines(got, names, rs, args.seeds)
    if worst:
        lines += [f"{studied}'s ten worst runs (longest lock first, then distance "
                  "over the oracle):", "",
                  table(["road", "v0 m/s", "seed", "over oracle", "longest lock s",
                         "torque 0, share of steps"],
                        [[road[1], f"{road[2]:g}", seed,
                          (f"{res['distance'] / got[('oracle', road, seed)]['distance']:.4f}"
                           if res["stopped"] else "did not stop"),
                          f"{res['longest']:.3f}", f"{res['released']:.2f}"]
                         for res, road, seed in worst[:10]]), ""]
    lines += [f"Every run, one row each: `{Path(args.out).with_suffix('.runs.csv').name}`.", ""]
    write_lines(args.out, lines)
    runs_file = Path(args.out).with_suffix(".runs.csv")
    write_runs(runs_file, got, rs, names, args.seeds)
    world = where.read_runs(runs_file)
    if world:                       # every controller against C, D and the peak slip
        where.plot(world, Path(args.out).with_suffix(".png"),
                   "Distance over the oracle's on the world surfaces, 20 m/s"
                   + ("" if args.actuator == "ideal" else f", {args.actuator} brake"))
    journal.close()                 # (the runs file now holds every run)
    return 0


def write_runs(path, got, rs, names, seeds) -> None:
    """Every run of the study, one CSV row each: controller, group, road, v0 [m/s],
    seed, stopped, distance [m], distance over the oracle's, longest lock [s], share
    of steps at torque 0, and the surface's B, C, D, E and peak slip (empty where the
    road is not one surface)."""
    import csv

    from ..io import atomic_path
    head = ["controller", "group", "road", "v0", "seed", "stopped", "distance_m",
            "over_oracle", "wheel_lock_longest_s", "torque_zero_share", "B", "C", "D", "E",
            "peak_slip"]
    rows = []
    for road in rs:
        s = getattr(parse_road(road[1]), "surface", None)       # (a change has none)
        shape = ([f"{s.B:g}", f"{s.C:g}", f"{s.D:g}", f"{s.E:g}", f"{-s.optimal_slip:.5f}"]
                 if s is not None else [""] * 5)
        for seed in range(seeds):
            ora = got[("oracle", road, seed)]
            for c in names:
                r = got[(c, road, seed)]
                over = (f"{r['distance'] / ora['distance']:.5f}"
                        if r["stopped"] and ora["stopped"] else "")
                rows.append([c, road[0], road[1], f"{road[2]:g}", seed,
                             str(bool(r["stopped"])).lower(),
                             f"{r['distance']:.3f}" if r["stopped"] else "", over,
                             f"{r['longest']:.4f}", f"{r['released']:.4f}", *shape])
    with atomic_path(Path(path).absolute()) as tmp, open(tmp, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(head)
        writer.writerows(rows)


def unstopped_lines(got, names, rs, seeds) -> list[str]:
    """The report's lines that list every run, of every controller, that did not stop
    (none when all stopped): a run that does not stop is never hidden in a summary."""
    unstopped = [(c, road, seed) for c in names for road in rs for seed in range(seeds)
                 if not got[(c, road, seed)]["stopped"]]
    if not unstopped:
        return []
    return ["Runs that did not stop within the run's time:", "",
            table(["controller", "road", "v0 m/s", "seed", "longest lock s",
                   "torque 0, share of steps"],
                  [[c, road[1], f"{road[2]:g}", seed, f"{got[(c, road, seed)]['longest']:.3f}",
                    f"{got[(c, road, seed)]['released']:.2f}"] for c, road, seed in unstopped]),
            ""]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
