"""Shared helpers for the study scripts: parallel runs with progress, tables."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor


def _ignore_interrupt() -> None:
    """A worker's start: Ctrl-C reaches the whole process group, and the main
    process alone answers it (:func:`interruptible_pool` stops the workers); a
    worker that took it too would print its own traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class interruptible_pool:
    """A process pool whose workers leave Ctrl-C to the main process: on any
    exception in the ``with`` block (Ctrl-C included) the runs in flight are
    dropped at once, not waited for, and the workers are stopped."""

    def __init__(self, workers: int):
        self.pool = ProcessPoolExecutor(workers, initializer=_ignore_interrupt)

    def __enter__(self) -> ProcessPoolExecutor:
        return self.pool

    def __exit__(self, kind, exc, tb) -> None:
        if kind is None:
            self.pool.shutdown(wait=True)
            return
        workers = list((getattr(self.pool, "_processes", None) or {}).values())
        self.pool.shutdown(wait=False, cancel_futures=True)
        for proc in workers:
            proc.terminate()


def run_parallel(fn, jobs, workers):
    """``[(job, fn(job)) ...]`` in job order, with a progress line on stderr."""
    t0 = time.time()
    results = []
    with interruptible_pool(workers) as pool:
        for i, res in enumerate(pool.map(fn, jobs), 1):
            results.append((jobs[i - 1], res))
            done = time.time() - t0
            left = done / i * (len(jobs) - i)
            print(f"\r{i}/{len(jobs)} runs, {done:.0f} s, about {left:.0f} s left   ",
                  end="", file=sys.stderr)
    print(file=sys.stderr)
    return results, time.time() - t0


def study_parser(doc: str, controllers, seeds: int = 3) -> argparse.ArgumentParser:
    """The arguments every study takes: ``--out``, ``--seeds``, ``--controllers``,
    ``--workers`` (its own are added to the parser returned)."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--seeds", type=int, default=seeds)
    ap.add_argument("--controllers", nargs="+", default=list(controllers))
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    return ap


def labelled_controller(label: str, variants: dict):
    """A controller by study label: ``variants[label]`` is ``(registered name,
    settings)``; any other label is a registered name with its defaults."""
    from .. import make_controller
    name, settings = variants.get(label, (label, {}))
    return make_controller(name, **settings)


def table(header, rows) -> str:
    """A Markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def run_cell(figures: str, longest_lock: float, stopped: int, runs: int) -> str:
    """A table cell of a group of runs: ``figures``, the longest lock [s], and how many
    stopped when not all did (a ratio over runs that did not all stop is said so)."""
    return (f"{figures}, lock {longest_lock:.3f} s"
            + ("" if stopped == runs else f", {stopped}/{runs} stopped"))


def write_lines(path, lines) -> None:
    """Write a generated Markdown file atomically and echo it."""
    from ..io import atomic_path
    with atomic_path(os.path.abspath(path)) as tmp:
        tmp.write_text("\n".join(lines))
    print("\n".join(lines))
