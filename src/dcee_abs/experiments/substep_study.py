"""How long the filter model's sub-steps may be: ``step_ratio`` 1 against 2.

``python -m dcee_abs.experiments.substep_study --out docs/substep_results.md``

1. **One-period error on the filter's own particles.** DCEE runs 20 m/s stops
   (dry, wet, snow; seeds 0-1); whenever the filter's mean speed first falls
   below 20, 10, 5, 3, 2, 1.5, 1, 0.8 and 0.6 m/s, its particles and the torque
   about to be applied are kept.  Each such cloud is predicted one period with
   ``step_ratio`` 1 and 2 and compared with 400 sub-steps: the error of the
   front wheel's speed ``R omega_f`` [m/s] (the sensor's standard deviation is
   0.2 m/s), and the mean sub-step count per particle (the cost).
2. **Closed loop.** DCEE at its defaults with either ratio, stops from 20 m/s
   on dry, wet, snow and dry to wet at 0.5 s, seeds 0..N-1: distance, worst
   ratio to the bound, wheel lock, step time.

Every number is measured here.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from .. import DRY, WET, TimeSwitchRoad, simulate
from ..control.dcee import DCEEController
from ..estimation.model import DoubleCornerModel
from .common import run_parallel, table, write_lines

SPEEDS = (20.0, 10.0, 5.0, 3.0, 2.0, 1.5, 1.0, 0.8, 0.6)
RATIOS = (1.0, 2.0)
ROADS = ("dry", "wet", "snow", "dry->wet@0.5s")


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


def _road(name):
    return TimeSwitchRoad(DRY, WET, 0.5) if name == "dry->wet@0.5s" else name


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
            m = DoubleCornerModel(model.vehicle, dt=model.dt, step_ratio=ratio)
            got = m.predict(values, u)
            err = np.abs(got[:, 1] - ref[:, 1]) * model.vehicle.R
            counts = m.substep_counts(values[:, 0], values[:, 3], values[:, 4], values[:, 5])
            row[ratio] = (float(counts.mean()), err)
        out.append(row)
    return out


def _closed_loop(job):
    ratio, surface, seed = job
    r = simulate(DCEEController(step_ratio=ratio), _road(surface), 20.0, seed=seed)
    m = r.metrics
    return {"distance": m.stop_distance_m, "ratio": m.distance_ratio, "lock": m.wheel_lock_s,
            "p99": m.controller_step_us_p99, "median": m.controller_step_us_median}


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


def part_closed_loop(seeds: int, workers: int) -> list[str]:
    jobs = [(ratio, road, seed) for ratio in RATIOS for road in ROADS for seed in range(seeds)]
    results, wall = run_parallel(_closed_loop, jobs, workers)
    rows = []
    for road in ROADS:
        for ratio in RATIOS:
            rs = [r for j, r in results if j[0] == ratio and j[1] == road]
            d = np.array([r["distance"] for r in rs])
            rows.append([road, f"{ratio:g}", f"{d.mean():.3f} +- {d.std(ddof=1):.3f}",
                         f"{max(r['ratio'] for r in rs):.3f}",
                         f"{max(r['lock'] for r in rs):.3f}",
                         f"{np.median([r['median'] for r in rs]):.0f} / "
                         f"{np.median([r['p99'] for r in rs]):.0f}"])
        base = np.array([r["distance"] for j, r in results if j[0] == RATIOS[0] and j[1] == road])
        new = np.array([r["distance"] for j, r in results if j[0] == RATIOS[1] and j[1] == road])
        se = np.sqrt(base.var(ddof=1) / base.size + new.var(ddof=1) / new.size)
        rows.append([road, "change", f"{100 * (new.mean() / base.mean() - 1):+.2f} % "
                     f"({(new.mean() - base.mean()) / se:+.1f} s.e.)", "", "", ""])
    header = ["road", "step_ratio", "distance m, mean +- sd", "worst ratio", "worst lock s",
              "step us median / p99"]
    return ["## Closed loop", "",
            f"{len(jobs)} DCEE stops from 20 m/s at the defaults but the ratio, seeds "
            f"0..{seeds - 1}, {wall:.0f} s on {workers} workers (step times with two runs "
            "sharing the machine).", "", table(header, rows), ""]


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
