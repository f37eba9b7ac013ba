"""Shared helpers for the study scripts: parallel runs with progress, tables."""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ..errors import InputError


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


def run_parallel(fn, jobs, workers, journal: "Journal | None" = None):
    """``[(job, fn(job)) ...]`` in job order, with a progress line on stderr.

    With a ``journal`` the runs it already holds are taken from it, not run again,
    and each new result is written to it as it comes (a study stopped half way,
    or killed, resumes where it was with the same command)."""
    t0 = time.time()
    held = journal.results if journal is not None else {}
    out = [held.get(journal.key(job), _TODO) if journal is not None else _TODO for job in jobs]
    todo = [i for i, res in enumerate(out) if res is _TODO]
    if len(todo) < len(jobs):
        print(f"{len(jobs) - len(todo)} of {len(jobs)} runs taken from {journal.path}",
              file=sys.stderr)
    with interruptible_pool(workers) as pool:
        for n, res in enumerate(pool.map(fn, [jobs[i] for i in todo]), 1):
            i = todo[n - 1]
            if journal is not None:
                journal.write(jobs[i], res)
            out[i] = res
            done = time.time() - t0
            left = done / n * (len(todo) - n)
            print(f"\r{n + len(jobs) - len(todo)}/{len(jobs)} runs, {done:.0f} s, about "
                  f"{left:.0f} s left   ", end="", file=sys.stderr)
    print(file=sys.stderr)
    return list(zip(jobs, out)), time.time() - t0


#: A run not done yet (in :func:`run_parallel`).
_TODO = object()


class Journal:
    """The runs of a study written as they finish, one JSON line each, so that a
    study stopped half way resumes with the same command.

    The first line names the study, the version of dcee-abs and a digest of the
    whole list of jobs; a journal of another study, another list of jobs or another
    version (whose defaults may differ) is refused with one line, never mixed in.
    A last line cut short (the process killed while writing it) is dropped and its
    run done again.  :meth:`close` removes the file once the study's own files are
    written (they then hold every run).

    Parameters
    ----------
    path : Path
        The journal file (created if missing).
    study : str
        The study's name.
    jobs : list
        Every job of the study; each must be JSON-serialisable (tuples become lists).
    """

    def __init__(self, path, study: str, jobs) -> None:
        from .. import InputError, __version__
        self.path = Path(path)
        digest = hashlib.sha256("\n".join(self.key(j) for j in jobs).encode()).hexdigest()
        head = {"study": study, "version": __version__, "jobs": len(jobs), "digest": digest}
        self.results: dict[str, object] = {}
        self.written = 0                            # (results appended by this start)
        if self.path.exists():
            text = self.path.read_text()
            if not text.endswith("\n"):            # a line cut short: dropped from the file
                text = text[:text.rfind("\n") + 1]
                with open(self.path, "r+") as f:
                    f.truncate(len(text.encode()))
            lines = text.split("\n")
            try:
                held = json.loads(lines[0])
            except ValueError:
                held = None
            if held != head:
                what = ("another version of dcee-abs" if isinstance(held, dict)
                        and held.get("digest") == digest else "another list of runs")
                raise InputError(f"{str(self.path)!r} is the journal of {what} "
                                 f"({held.get('version') if isinstance(held, dict) else '?'}"
                                 f"): remove it or give this study its own --out")
            for line in lines[1:]:
                try:
                    key, res = json.loads(line)
                except ValueError:
                    continue                        # (the cut-short last line, or none)
                self.results[key] = res
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(json.dumps(head) + "\n")
        self._file = open(self.path, "a")

    def key(self, job) -> str:
        """The job as a JSON string (its identity in the journal)."""
        return json.dumps(job)

    def write(self, job, result) -> None:
        """Append ``result`` of ``job`` and flush it to the disk."""
        from ..io import jsonable
        self._file.write(json.dumps([self.key(job), result], default=jsonable) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self.written += 1

    def close(self, remove: bool = True) -> None:
        """Close the file; remove it unless ``remove`` is false."""
        self._file.close()
        if remove:
            self.path.unlink(missing_ok=True)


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


def check_labels(ap: argparse.ArgumentParser, labels, variants: dict) -> None:
    """Build each study label's controller once, before any worker starts: an
    unknown label or a bad setting ends the study with one line (``ap.error``)
    instead of a worker's traceback."""
    for label in labels:
        try:
            labelled_controller(label, variants)
        except InputError as e:
            ap.error(f"--controllers {label}: {e} (or a study label: "
                     f"{', '.join(sorted(variants))})")


def workers_text(n: int) -> str:
    """``"1 worker"`` or ``"n workers"`` (the reports' wall-time line)."""
    return f"{n} worker" if n == 1 else f"{n} workers"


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
