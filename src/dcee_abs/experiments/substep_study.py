"""How long the filter model's sub-steps may be: ``step_ratio`` 1 against 2.

``python -m dcee_abs.experiments.substep_study --out docs/results/substep.md``

1. **One-period error on the filter's own particles.** DCEE runs 20 m/s stops
   (dry, wet, snow; seeds 0-1); whenever the filter's mean speed first falls
   below 20, 10, 5, 3, 2, 1.5, 1, 0.8 and 0.6 m/s, its particles and the torque
   about to be applied are kept.  Each such cloud is predicted one period with
   ``step_ratio`` 1 and 2 (at every speed) and compared with 400 sub-steps:
   the error of the front wheel's speed ``R omega_f`` [m/s] (the sensor's
   standard deviation is 0.2 m/s), and the mean sub-step count per particle
   (the cost).
2. **Closed loop.** DCEE at its defaults with the rule of version 0.2 (ratio
   1), that of 0.3-0.9.22 (ratio 2 below 1 m/s), ratio 2 below 3 m/s, the default
   (ratio 2 below 5 m/s, :data:`~dcee_abs.estimation.model.STEP_RATIO_BELOW`) and
   ratio 2 at every speed; stops
   from 20 m/s on dry, wet, snow and dry to wet at 0.5 s and at 9 m, seeds
   0..N-1: distance, worst ratio to the bound (also over seeds 0-3, those of
   the DCEE issue's acceptance), wheel lock, step time.

Every number is measured here.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from .. import simulate
from ..control.dcee import DCEEController
from ..estimation.model import DoubleCornerModel
from ..road import parse_road
from .common import run_parallel, table, workers_text, write_lines

SPEEDS = (20.0, 10.0, 5.0, 3.0, 2.0, 1.5, 1.0, 0.8, 0.6)
RATIOS = (1.0, 2.0)
ROADS = ("dry", "wet", "snow", "dry->wet@0.5s", "dry->wet@9m")
#: The rule the later ones are paired against (the start of its name).
PREVIOUS = "0.9.22"
#: The closed-loop variants: (name, DCEEController keywords).
RULES = (("0.2: ratio 1", {"step_ratio": 1.0}),
         ("0.9.22: ratio 2 below 1 m/s", {"step_ratio_below": 1.0}),
         ("ratio 2 below 3 m/s", {"step_ratio_below": 3.0}),
         ("default: ratio 2 below 5 m/s", {}),
         ("ratio 2 at every speed", {"step_ratio": 2.0, "step_ratio_below": float("inf")}))


class _Recording(DCEEController):
    """DCEE that keeps the particles and the next torque at given filter speeds."""

    def __init__(self, speeds=SPEEDS, **kw):
        super().__init__(**kw)
        self._speeds = list(speeds)
        self.clouds: list[tuple[float, np.ndarray, float]] = []

    def step(self, measurement):
        u = super().step(measurement)
        values = self.filter.particles.values
        U = float(self.filter.posterior().mean[0])
        while self._speeds and U <= self._speeds[0]:
            self._speeds.pop(0)
            self.clouds.append((U, values.copy(), u))
        return u


def _clouds(job):
    surface, seed = job
    ctrl = _Recording()
    simulate(ctrl, surface, 20.0, seed=seed)
    out = []
    model = ctrl.filter.model
    fine = DoubleCornerModel(model.vehicle, dt=model.dt, substeps=400, max_substeps=400)
    for target, (U, values, u) in zip(SPEEDS, ctrl.clouds):
        ref = fine.predict(values, u)
        row = {"speed": target, "U": U}
        for ratio in RATIOS:
            m = DoubleCornerModel(model.vehicle, dt=model.dt, step_ratio=ratio,
                                  step_ratio_below=float("inf"))
            got = m.predict(values, u)
            err = np.abs(got[:, 1] - ref[:, 1]) * model.vehicle.R
            counts = m.substep_counts(values[:, 0], values[:, 3], values[:, 4], values[:, 5])
            row[ratio] = (float(counts.mean()), err)
        out.append(row)
    return out


def _closed_loop(job):
    rule, surface, seed = job
    r = simulate(DCEEController(**dict(RULES)[rule]), parse_road(surface), 20.0, seed=seed)
    m = r.metrics
    return {"distance": m.stop_distance_m, "ratio": m.distance_ratio, "lock": m.wheel_lock_s,
            "p99": m.controller_step_us_p99, "median": m.controller_step_us_median,
            "D_error": (r.estimator or {}).get("D_rel_error_final")}


def part_accuracy(workers: int) -> list[str]:
    jobs = [(s, seed) for s in ("dry", "wet", "snow") for seed in (0, 1)]
    results, wall = run_parallel(_clouds, jobs, workers)
    rows = []
    for speed in SPEEDS:
        cells = [r for _, rs in results for r in rs if r["speed"] == speed]
        if not cells:
            continue
        row = [f"{speed:g}", len(cells)]
        for ratio in RATIOS:
            row.append(f"{np.mean([c[ratio][0] for c in cells]):.1f}")
        for ratio in RATIOS:
            err = np.concatenate([c[ratio][1] for c in cells])
            row.append(f"{np.percentile(err, 99):.3f} / {err.max():.3f}")
        rows.append(row)
    header = ["filter speed below m/s", "clouds", "sub-steps, ratio 1", "ratio 2",
              "error p99 / max m/s, ratio 1", "ratio 2"]
    return ["## One-period error of the front wheel speed on the filter's own particles", "",
            f"{len(jobs)} DCEE stops (dry, wet, snow; seeds 0-1; 2000 particles), {wall:.0f} s. "
            "Error against 400 sub-steps, pooled over the particles of every cloud; "
            "sub-steps: mean per particle.", "", table(header, rows), ""]


def _d_error(rs) -> str:
    errs = [r["D_error"] for _, r in rs]
    if any(e is None or e != e for e in errs):
        return "-"
    first = [r["D_error"] for s, r in rs if s < 3]
    return f"{100 * np.mean(errs):.2f} / {100 * max(errs):.2f} ({100 * max(first):.2f})"


def part_closed_loop(seeds: int, workers: int) -> list[str]:
    jobs = [(rule, road, seed) for rule, _ in RULES for road in ROADS for seed in range(seeds)]
    results, wall = run_parallel(_closed_loop, jobs, workers)
    rows = []
    for road in ROADS:
        base = previous = None
        for rule, _ in RULES:
            rs = sorted(((j[2], r) for j, r in results if j[0] == rule and j[1] == road),
                        key=lambda sr: sr[0])
            d = np.array([r["distance"] for _, r in rs])
            if base is None:
                base, change = d, ""
            else:
                se = np.sqrt(base.var(ddof=1) / base.size + d.var(ddof=1) / d.size)
                change = (f"{100 * (d.mean() / base.mean() - 1):+.2f} % "
                          f"({(d.mean() - base.mean()) / se:+.1f} s.e.)")
            if rule.startswith(PREVIOUS):
                previous, paired = d, ""
            elif previous is None:
                paired = ""
            else:                         # seed by seed against the rule before this one
                diff = 100 * (d / previous - 1)
                paired = (f"{diff.mean():+.3f} % (se {diff.std(ddof=1) / np.sqrt(diff.size):.3f}), "
                          f"{int((diff < 0).sum())} / {int((diff > 0).sum())}")
            rows.append([road, rule, f"{d.mean():.3f} +- {d.std(ddof=1):.3f}", change, paired,
                         f"{max(r['ratio'] for _, r in rs):.3f}",
                         f"{max(r['ratio'] for s, r in rs if s < 4):.3f}",
                         f"{max(r['lock'] for _, r in rs):.3f}", _d_error(rs),
                         f"{np.median([r['median'] for _, r in rs]):.0f} / "
                         f"{np.median([r['p99'] for _, r in rs]):.0f}"])
    header = ["road", "sub-step rule", "distance m, mean +- sd", "change of the mean",
              "paired against 0.9.22's, shorter / longer", "worst ratio", "worst ratio, seeds 0-3", "worst lock s",
              "D error at the end %, mean / worst (seeds 0-2)", "step us median / p99"]
    return ["## Closed loop", "",
            f"{len(jobs)} DCEE stops from 20 m/s at the defaults but the sub-step rule, seeds "
            f"0..{seeds - 1}, {wall:.0f} s on {workers_text(workers)} (step times with two runs "
            "sharing the machine). Change: against the rule of 0.2, in standard errors of "
            "the difference of the means. Paired: each seed's distance against its own "
            "under 0.9.22's rule (ratio 2 below 1 m/s), the mean and its standard error, "
            "and how many seeds stop shorter and longer.", "", table(header, rows), ""]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dcee_abs.experiments.substep_study",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=16, help="seeds of the closed-loop part")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--part", choices=("accuracy", "closed-loop", "all"), default="all")
    ap.add_argument("--out", help="write the Markdown here as well")
    args = ap.parse_args(argv)
    if args.seeds < 2 or args.workers < 1:
        print(f"error: --seeds {args.seeds} must be >= 2 and --workers {args.workers} >= 1",
              file=sys.stderr)
        return 2
    lines = ["# Sub-step length of the filter model (generated by `python -m "
             "dcee_abs.experiments.substep_study`)", ""]
    if args.part in ("accuracy", "all"):
        lines += part_accuracy(args.workers)
    if args.part in ("closed-loop", "all"):
        lines += part_closed_loop(args.seeds, args.workers)
    if args.out:
        write_lines(args.out, lines)
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
