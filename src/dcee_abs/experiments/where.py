"""Where each controller loses distance: a robustness runs file by bands of the curve.

``python -m dcee_abs.experiments.where docs/results/X.runs.csv --out docs/results/X_where.md``
reads the ``.runs.csv`` that :mod:`~dcee_abs.experiments.robustness` writes beside
its report (one row per run) and, for every controller in it but the oracle, tables
the distance over the oracle's on the same road and seed by bands of the surface's
C (the peak's sharpness), D (the peak friction) and peak slip: runs, how many stopped,
median, 95th percentile and worst, and the longest lock.  A plot beside the file
draws each run (one row of axes per controller; locks above 0.1 s in red).  Nothing
is run again: the figures are the runs file's, and the file names the command.
Runs that did not stop have no ratio; they are counted in each band's ``stopped``
and listed below the tables, never dropped silently.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from ..metrics import FMVSS_LOCK_TIME
from .common import table, write_lines

#: Band edges of each surface column: ``(column, label, edges)``; a band is
#: ``[lo, hi)``, the last one open above.
BANDS = (("C", "C (the peak's sharpness)", (1.4, 1.6, 1.8)),
         ("D", "D (peak friction)", (0.15, 0.4, 0.8)),
         ("peak_slip", "peak slip", (0.035, 0.06, 0.1)))
_NEEDED = ("controller", "group", "road", "v0", "seed", "stopped", "over_oracle",
           "wheel_lock_longest_s", "C", "D", "peak_slip")


class RunsFileError(ValueError):
    """A runs file that cannot be read as one of the robustness study's."""


def read_runs(path, groups=("world",)) -> list[dict]:
    """The runs of ``path`` on one-surface roads of ``groups``, without the oracle's.

    Parameters
    ----------
    path : str or Path
        A ``.runs.csv`` of :mod:`~dcee_abs.experiments.robustness`.
    groups : tuple of str
        Road groups kept (``world``, ``ice``; the changes have no one surface).

    Returns
    -------
    list of dict
        One per run: ``controller``, ``road``, ``v0`` [m/s], ``seed``, ``stopped``
        (bool), ``over`` (distance over the oracle's, NaN if either did not stop),
        ``longest`` (longest lock [s]), ``C``, ``D``, ``peak_slip`` [-].

    Raises
    ------
    RunsFileError
        The file is missing, lacks a column, or holds a value that is not a number.
    """
    path = Path(path)
    if not path.is_file():
        raise RunsFileError(f"runs file {str(path)!r} not found")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in _NEEDED if c not in (reader.fieldnames or ())]
        if missing:
            raise RunsFileError(f"runs file {str(path)!r} has no column {missing[0]!r}")
        rows = list(reader)
    out = []
    for line, r in enumerate(rows, 2):
        if r["controller"] == "oracle" or r["group"] not in groups or r["C"] == "":
            continue
        try:
            run = {"controller": r["controller"], "road": r["road"], "v0": float(r["v0"]),
                   "seed": int(r["seed"]), "stopped": r["stopped"] == "true",
                   "over": float(r["over_oracle"]) if r["over_oracle"] else float("nan"),
                   "longest": float(r["wheel_lock_longest_s"]),
                   **{k: float(r[k]) for k in ("C", "D", "peak_slip")}}
        except ValueError as e:
            raise RunsFileError(f"runs file {str(path)!r} line {line}: {e}") from None
        out.append(run)
    return out


def _band_names(edges) -> list[str]:
    cuts = [f"{e:g}" for e in edges]
    return ([f"< {cuts[0]}"] + [f"{a} - {b}" for a, b in zip(cuts, cuts[1:])]
            + [f">= {cuts[-1]}"])


def band_rows(runs: list[dict], column: str, edges) -> list[list]:
    """One table row per band of ``column``: band, runs, stopped, median / p95 /
    worst over the oracle (of the runs where both stopped), longest lock [s] and
    runs with a lock above :data:`FMVSS_LOCK_TIME`."""
    names = _band_names(edges)
    idx = np.searchsorted(np.asarray(edges, float), [r[column] for r in runs], side="right")
    rows = []
    for b, name in enumerate(names):
        sel = [r for r, i in zip(runs, idx) if i == b]
        if not sel:
            continue
        over = np.array([r["over"] for r in sel if np.isfinite(r["over"])])
        longest = max(r["longest"] for r in sel)
        rows.append([name, len(sel), f"{sum(r['stopped'] for r in sel)}/{len(sel)}",
                     *((f"{np.median(over):.4f}", f"{np.percentile(over, 95):.4f}",
                        f"{over.max():.4f}") if over.size else ("-", "-", "-")),
                     f"{longest:.3f}", sum(r["longest"] > FMVSS_LOCK_TIME for r in sel)])
    return rows


def plot(runs: list[dict], path, title: str) -> None:
    """Each run's distance over the oracle's against C, D and the peak slip, one row
    of axes per controller (runs with a lock above 0.1 s in red; runs that did not
    stop are not drawn and the row's title counts them)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io import save_figure
    controllers = list(dict.fromkeys(r["controller"] for r in runs))
    fig, axes = plt.subplots(len(controllers), len(BANDS), squeeze=False,
                             figsize=(15, 3.6 * len(controllers)), constrained_layout=True)
    for row, c in zip(axes, controllers):
        mine = [r for r in runs if r["controller"] == c]
        drawn = [r for r in mine if np.isfinite(r["over"])]
        lost = len(mine) - len(drawn)
        for ax, (column, label, _) in zip(row, BANDS):
            for locked, style in ((False, dict(s=10)), (True, dict(s=18, color="red"))):
                pts = [(r[column], r["over"]) for r in drawn
                       if (r["longest"] > FMVSS_LOCK_TIME) == locked]
                if pts:
                    x, y = zip(*pts)
                    ax.scatter(x, y, label="lock > 0.1 s" if locked else "no lock > 0.1 s",
                               **style)
            ax.set_xlabel(label)
            ax.set_ylabel(f"{c}: distance / oracle's [-]")
            ax.grid(True, alpha=0.3)
            if column == "D":
                ax.set_xscale("log")
        row[0].set_title(f"{c}: {len(drawn)} runs" + (f", {lost} not stopped (not drawn)"
                                                      if lost else ""), loc="left")
        row[0].legend(loc="upper left", fontsize=8)
    fig.suptitle(title)
    save_figure(fig, Path(path))
    plt.close(fig)


def report(runs: list[dict], command: str, source: str) -> list[str]:
    """The Markdown lines of the bands' tables of ``runs`` (see the module)."""
    lines = [f"# Where each controller loses distance (generated by `{command}`)", "",
             f"From `{source}` ({len(runs)} runs on one-surface roads, the oracle's "
             "beside each; nothing run again). Over the oracle: distance over the "
             "oracle's on the same road and seed, of the runs where both stopped. "
             f"Longest lock: the longest continuous front lock above 15 km/h.", ""]
    head = ["band", "runs", "stopped", "over oracle median", "p95", "worst",
            "longest lock s", f"runs with lock > {FMVSS_LOCK_TIME:g} s"]
    for c in dict.fromkeys(r["controller"] for r in runs):
        mine = [r for r in runs if r["controller"] == c]
        lines += [f"## {c}", ""]
        for column, label, edges in BANDS:
            lines += [f"By {label}:", "", table(head, band_rows(mine, column, edges)), ""]
    unstopped = [r for r in runs if not r["stopped"]]
    if unstopped:
        lines += ["Runs that did not stop:", "",
                  table(["controller", "road", "v0 m/s", "seed", "longest lock s"],
                        [[r["controller"], r["road"], f"{r['v0']:g}", r["seed"],
                          f"{r['longest']:.3f}"] for r in unstopped]), ""]
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", help="a .runs.csv of the robustness study")
    ap.add_argument("--out", required=True, help="the Markdown file (a .png goes beside it)")
    ap.add_argument("--groups", nargs="+", choices=("world", "ice"), default=["world"])
    args = ap.parse_args(argv)
    try:
        runs = read_runs(args.runs, tuple(args.groups))
    except RunsFileError as e:
        ap.exit(2, f"error: {e}\n")
    if not runs:
        ap.exit(2, f"error: runs file {args.runs!r} has no run of a controller on the "
                   f"groups {' '.join(args.groups)}\n")
    command = (f"python -m dcee_abs.experiments.where {args.runs}"
               + ("" if args.groups == ["world"] else f" --groups {' '.join(args.groups)}"))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    png = Path(args.out).with_suffix(".png")
    write_lines(args.out, report(runs, command, Path(args.runs).name)
                + [f"Each run against C, D and the peak slip: `{png.name}`.", ""])
    plot(runs, png, f"Distance over the oracle's by the curve ({Path(args.runs).name})")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
