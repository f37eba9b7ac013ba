"""``dcee-abs reproduce``: every figure of the paper and the comparison table, from scratch.

Runs (per seed, spread over the machine's cores; the same seeds give the same
report):

* DCEE, CSP, Bisection and the oracle from 20 m/s on dry, wet and snow;
* DCEE on dry to wet at 0.5 s, with and without retrogressive resampling;
* DCEE from 10 to 100 mph on dry (seed 0);
* a short fault matrix: DCEE on dry (seed 0) with the hydraulic brake, toothed
  wheel sensors and four sensor faults (``experiments/reliability.py`` has
  the whole matrix); not in the quick version.

Writes into ``--out`` (default ``reproduce/``): one PNG and one SVG per figure,
``table.md`` (the paper's headline numbers beside ours, mean and spread over
seeds, and every controller's ratio to the bound), ``report.md`` and a
self-contained ``report.html`` (figures embedded), ``results.json``.
``--quick`` makes a small version (one seed, 8 m/s, two sweep speeds) for tests.
"""

from __future__ import annotations

import base64
import html
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import make_controller, simulate
from ..control.dcee import PAPER_SETTINGS
from ..paper import RESULTS
from ..road import parse_road
from ..io import atomic_path, save_figure
from ..metrics import STATE_ERROR_STEP, friction_tracking_error
from . import figures, reliability
from .common import run_parallel, table

MPH = 0.44704
PAPER = RESULTS
CONTROLLERS = ("dcee", "csp", "bisection", "oracle")
SURFACES = ("dry", "wet", "snow")


@dataclass(frozen=True)
class Plan:
    """What to run: seeds, the main speed, the switch time and the sweep speeds."""

    seeds: int
    v0: float
    t_switch: float
    sweep_mph: tuple[int, ...]

    faults: bool = False

    @classmethod
    def full(cls, seeds: int = 3) -> "Plan":
        return cls(seeds, 20.0, 0.5, tuple(range(10, 101, 10)), faults=True)

    @classmethod
    def quick(cls) -> "Plan":
        return cls(1, 8.0, 0.3, (10, 20))


def _paper(controller: str) -> dict:
    """The settings that make ``controller`` the paper's (DCEE: no guard, no wide prior)."""
    return dict(PAPER_SETTINGS) if controller == "dcee" else {}


def _run(job):
    if job[0] == "faults":
        return reliability.run_one(job[1])
    kind, controller, road, v0, seed, settings = job
    return simulate(make_controller(controller, **settings), parse_road(road), v0, seed=seed)


def _jobs(plan: Plan):
    jobs = []
    for seed in range(plan.seeds):
        for c in CONTROLLERS:
            for s in SURFACES:
                jobs.append(("main", c, s, plan.v0, seed, _paper(c)))
        for retro in (True, False):
            jobs.append(("switch", "dcee", f"dry->wet@{plan.t_switch!r}s", plan.v0, seed,
                         {**PAPER_SETTINGS, "retrogressive": retro}))
    for mph in plan.sweep_mph:
        jobs.append(("sweep", "dcee", "dry", mph * MPH, 0, dict(PAPER_SETTINGS)))
    if plan.faults:
        jobs += [("faults", j) for j in reliability.short_jobs()]
    return jobs


def _ms(values, fmt="{:.3f}"):
    v = np.array([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return "never"
    spread = f" +- {fmt.format(v.std())}" if v.size > 1 else ""
    return fmt.format(v.mean()) + spread


def build_table(runs, plan: Plan) -> tuple[str, dict]:
    """The headline table and the numbers behind it."""
    def pick(kind, c=None, s=None, retro=None):
        return [r for (j, r) in runs if j[0] == kind and (c is None or j[1] == c)
                and (s is None or j[2] == s)
                and (retro is None or j[5].get("retrogressive", True) == retro)]

    dcee = pick("main", "dcee", "dry")
    t_d = [r.metrics.stop_time_s for r in dcee]
    d_d = [r.metrics.stop_distance_m for r in dcee]
    rows, numbers = [], {}
    rows.append([f"DCEE stop time from {plan.v0:g} m/s, dry", f"{PAPER['dcee_time']} s",
                 _ms(t_d) + " s"])
    rows.append([f"DCEE stop distance from {plan.v0:g} m/s, dry", f"{PAPER['dcee_distance']} m",
                 _ms(d_d, "{:.2f}") + " m"])
    for c in ("csp", "bisection"):
        rs = pick("main", c, "dry")
        slower = [r.metrics.stop_time_s / t - 1 for r, t in zip(rs, t_d)]
        longer = [r.metrics.stop_distance_m - d for r, d in zip(rs, d_d)]
        rows.append([f"{c} slower than DCEE (stop time), dry",
                     f"{100 * PAPER[c + '_slower']:.1f} %",
                     _ms([100 * x for x in slower], "{:.1f}") + " %"])
        rows.append([f"{c} longer than DCEE (distance), dry", f"{PAPER[c + '_longer']} m",
                     _ms(longer, "{:.2f}") + " m"])
        numbers[c] = {"slower": slower, "longer": longer}
    state = [r.estimator["state_rel_error_step13"] for r in pick("main", "dcee")]
    rows.append([f"DCEE state error after {STATE_ERROR_STEP} steps (all surfaces)",
                 f"< {100 * PAPER['state_error']:.1f} %",
                 _ms([100 * x for x in state], "{:.2f}") + " %"])
    sw_on, sw_off = pick("switch", retro=True), pick("switch", retro=False)
    track = [friction_tracking_error(r.signals) for r in sw_on]
    rows.append(["friction tracking error, steady state, dry to wet", f"<= {PAPER['tracking_error']}",
                 _ms(track, "{:.4f}")])
    rec_on = [r.estimator.get("reconverge_time_s") for r in sw_on]
    rec_off = [r.estimator.get("reconverge_time_s") for r in sw_off]
    rows.append(["D re-convergence after the change, with retrogressive",
                 f"{PAPER['reconverge_with']} s",
                 _ms(rec_on) + f" s ({sum(x is not None for x in rec_on)}/{len(rec_on)} runs)"])
    rows.append(["D re-convergence after the change, without",
                 f"about {PAPER['reconverge_without']} s",
                 _ms(rec_off) + f" s ({sum(x is not None for x in rec_off)}/{len(rec_off)} runs)"])
    lines = [table(["figure", "paper", f"ours (mean +- sd, {plan.seeds} seed(s))"], rows), ""]
    rows = []
    for c in CONTROLLERS:
        cells = [c]
        for s in SURFACES:
            rs = pick("main", c, s)
            ratios = [r.metrics.distance_ratio for r in rs]
            lock = max(r.metrics.wheel_lock_s for r in rs)
            cells.append(f"{_ms(ratios, '{:.4f}')} (lock {lock:.2f} s)")
        rows.append(cells)
    rs = sw_on
    rows.append(["dcee, dry to wet"] + [f"{_ms([r.metrics.distance_ratio for r in rs], '{:.4f}')}"
                                        " (time switch)", "", ""])
    lines += ["Stop distance over the analytic bound (SPEC 8), mean +- sd:", "",
              table(["controller"] + list(SURFACES), rows), ""]
    numbers.update({"dcee_time": t_d, "dcee_distance": d_d, "state_error": state,
                    "tracking_error": track, "reconverge_with": rec_on,
                    "reconverge_without": rec_off})
    return "\n".join(lines), numbers


def make_figures(runs, plan: Plan):
    """``[(file stem, title, Figure)]`` for every figure of SPEC 9."""
    def first(kind, c=None, s=None, retro=None, seed=0):
        for j, r in runs:
            if (j[0] == kind and (c is None or j[1] == c) and (s is None or j[2] == s)
                    and (retro is None or j[5].get("retrogressive", True) == retro)
                    and j[4] == seed):
                return r
        raise LookupError((kind, c, s, retro))

    sweep = [r for j, r in runs if j[0] == "sweep"]
    inset = min(sweep, key=lambda r: abs(r.settings["v0_mps"] - 30 * MPH))
    on, off = first("switch", retro=True), first("switch", retro=False)
    return [
        ("fig01_slip_friction", "Fig. 1: slip-friction curves and wheel acceleration",
         figures.fig1_slip_curves()),
        ("fig04_D_without_retrogressive", "Fig. 4: D without retrogressive resampling",
         figures.fig4_D_without_retrogressive(off)),
        ("fig05_speed_sweep", "Fig. 5: speed sweep on dry, with the estimation inset",
         figures.fig5_speed_sweep(sweep, inset)),
        ("fig06_estimated_curves", "Fig. 6: estimated and true curves",
         figures.fig6_estimated_curves([first("main", "dcee", s) for s in SURFACES])),
        ("fig07_parameters_dry_to_wet", "Fig. 7: tyre parameters, dry to wet",
         figures.fig7_parameters(on)),
        ("fig08_forces_dry_to_wet", "Fig. 8: tyre forces, dry to wet", figures.fig8_forces(on)),
        ("fig09_uncertainty", "Fig. 9: uncertainty with and without retrogressive",
         figures.fig9_uncertainty(on, off)),
        ("fig10_11_comparison", "Figs. 10-11: DCEE, CSP and Bisection",
         figures.fig10_11_comparison([first("main", c, "dry") for c in ("dcee", "csp",
                                                                         "bisection")])),
    ]


def reproduce(out: Path, plan: Plan, workers: int, log=print) -> list[Path]:
    """Run everything, write every file; return the paths written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    jobs = _jobs(plan)
    log(f"reproduce: {len(jobs)} runs on {workers} worker(s)")
    t0 = time.time()
    results, wall = run_parallel(_run, jobs, workers)
    runs = [(j, r) for j, r in results if j[0] != "faults"]
    faults = {j[1]: r for j, r in results if j[0] == "faults"}
    log(f"reproduce: runs done in {wall:.0f} s; drawing")
    written = []
    figs = make_figures(runs, plan)
    for stem, _, fig in figs:
        for ext in ("png", "svg"):
            save_figure(fig, out / f"{stem}.{ext}")
            written.append(out / f"{stem}.{ext}")
        plt.close(fig)
    tab, numbers = build_table(runs, plan)
    if faults:
        tab += ("\nSensor faults and a real brake (DCEE with its fault handling, dry, "
                "20 m/s, seed 0; the whole matrix: `docs/reliability.md`):\n\n"
                + "\n".join(reliability.short_matrix(faults)) + "\n")
        numbers["faults"] = [{"job": list(j), **r} for j, r in faults.items()]
    header = (f"# dcee-abs reproduce\n\n{len(jobs)} runs, seeds 0..{plan.seeds - 1}, "
              f"main speed {plan.v0:g} m/s, {wall:.0f} s of simulation on {workers} worker(s)"
              f"{' (quick version)' if plan.seeds == 1 and plan.v0 != 20.0 else ''}. "
              "DCEE is the paper's controller (no lock guard, no wide prior: "
              "`PAPER_SETTINGS`); the fault rows are DCEE at its defaults, with both.\n")
    with atomic_path(out / "table.md") as tmp:
        tmp.write_text(tab + "\n")
    written.append(out / "table.md")
    body = [header, "## The paper's numbers beside ours", "", tab, ""]
    for stem, title, _ in figs:
        body += [f"## {title}", "", f"![{title}]({stem}.png)", ""]
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text("\n".join(body))
    written.append(out / "report.md")
    with atomic_path(out / "report.html") as tmp:
        tmp.write_text(_html(header, tab, [(stem, title) for stem, title, _ in figs], out))
    written.append(out / "report.html")
    with atomic_path(out / "results.json") as tmp:
        tmp.write_text(json.dumps({"plan": plan.__dict__, "numbers": numbers,
                                   "runs": [{"job": list(j[:5]), **r.summary()} for j, r in runs]},
                                  indent=1, default=float))
    written.append(out / "results.json")
    log(f"reproduce: wrote {len(written)} files to {out} in {time.time() - t0:.0f} s")
    return written


def _md_to_html(text: str) -> str:
    """Paragraphs and pipe tables of our own Markdown, as HTML."""
    out, rows = [], []

    def flush():
        if rows:
            cells = [[c.strip() for c in r.strip().strip("|").split("|")] for r in rows]
            head = "".join(f"<th>{html.escape(c)}</th>" for c in cells[0])
            body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>"
                           for r in cells[1:])
            out.append(f"<table><tr>{head}</tr>{body}</table>")
            rows.clear()

    for line in text.splitlines():
        if line.startswith("|"):
            if "---" not in line:
                rows.append(line)
            continue
        flush()
        if line.startswith("# "):
            out.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.strip():
            out.append(f"<p>{html.escape(line)}</p>")
    flush()
    return "\n".join(out)


def _html(header, tab, figs, out: Path) -> str:
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>dcee-abs reproduce</title>",
             "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
             "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;"
             "padding:4px 8px}img{max-width:100%}</style></head><body>",
             _md_to_html(header), "<h2>The paper's numbers beside ours</h2>", _md_to_html(tab)]
    for stem, title in figs:
        data = base64.b64encode((out / f"{stem}.png").read_bytes()).decode()
        parts.append(f"<h2>{html.escape(title)}</h2><img alt='{html.escape(title)}' "
                     f"src='data:image/png;base64,{data}'>")
    parts.append("</body></html>")
    return "\n".join(parts)


def default_workers() -> int:
    return max(1, os.cpu_count() or 1)
