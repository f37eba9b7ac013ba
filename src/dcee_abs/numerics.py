"""Compile options of the kernels, the kernel-cache guard, and array conversion.

Plain Python: the compiled code itself lives in the ``_kernels.py`` modules
(one per role package, and :mod:`dcee_abs._kernels` for the branch-free maths
they share).  Those modules import the options below; importing this module
first drops cached kernels that are older than the package's sources
(:func:`refresh_kernel_cache`).
"""

from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path

import numpy as np

#: Compile options of the estimator's and the controller's kernels: cached on
#: disk, IEEE division (no Python ZeroDivisionError branch, which would stop
#: vectorisation) and fused multiply-add allowed (one rounding instead of two;
#: nothing else of "fast math": NaN, inf and the order of operations are kept).
KERNEL = dict(cache=True, error_model="numpy", fastmath={"contract"})
# No kernel lets the compiler reorder a sum ("reassoc"): it would split it into the
# CPU's vector lanes, and AVX2 and AVX-512 would round it differently (a seed gave
# another run on another machine). Long sums add in lanes written in the code
# (``estimation._kernels.lane_sum_of_products``), which vectorise to any width.

#: The truth model's options: plain IEEE arithmetic, every product rounded, so
#: that exact equilibria stay exact (``omega = U / R`` gives zero slip).
STRICT = dict(cache=True, error_model="numpy")
#: Small functions inlined into the kernels that call them by numba itself
#: (they take the caller's options: the slip of eq. 9 stays exact in the
#: plant).  Each such call is typed again inside its caller, so only cheap
#: bodies are inlined this way.
INLINE = dict(cache=True, error_model="numpy", inline="always")
#: The Magic Formula (eq. 8, with the branch-free maths inlined into it):
#: compiled once per signature, fused multiply-add allowed, and marked
#: ``alwaysinline`` for LLVM, which inlines it into each caller's loop (so that
#: the loop still vectorises).  numba-level inlining of its long body (two arc
#: tangents, a sine and cosine) into every call site made the first compilation
#: of the filter's prediction take about 30 s; this way it takes about 2.5 s
#: (docs/performance.md).  Its rounding is the same in the plant and the
#: filter; no exact equilibrium rests on it (zero slip gives exactly zero).
MATHS = dict(cache=True, error_model="numpy", forceinline=True, fastmath={"contract"})
#: Numpy ufuncs compiled from the scalar functions (the public array API).
UFUNC = dict(cache=True)



def refresh_kernel_cache(package_dir: str | os.PathLike) -> bool:
    """Drop the package's cached kernels when any of its sources has changed.

    numba checks a cached kernel only against the file it is defined in, not
    against the files of the functions it inlines (a kernel of the filter model
    compiled with an older Magic Formula from ``road/tyre.py`` would be loaded
    as it was).  Here a digest of every ``.py`` file of the package is kept
    beside the caches (``__pycache__/kernels.stamp``); when it differs, the
    cached kernels (``*.nbi``, ``*.nbc``) are deleted, so that each is compiled
    again on first use.  Only the package's own ``__pycache__`` folders are
    managed, which is where numba caches a source tree that is edited in
    place (an installed copy is rewritten whole on upgrade, which numba does
    notice).  Returns whether the caches were dropped.
    """
    root = Path(package_dir)
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    stamp = root / "__pycache__" / "kernels.stamp"
    try:
        if stamp.read_text() == digest.hexdigest():
            return False
    except OSError:
        pass
    for cached in (*root.rglob("__pycache__/*.nbi"), *root.rglob("__pycache__/*.nbc")):
        cached.unlink(missing_ok=True)
    try:
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"kernels.stamp.{os.getpid()}")
        tmp.write_text(digest.hexdigest())
        os.replace(tmp, stamp)
    except OSError:                 # a read-only install: numba keeps its caches elsewhere
        pass
    return True


refresh_kernel_cache(Path(__file__).parent)


def kernels_cached(package_dir: str | os.PathLike | None = None) -> bool:
    """Whether compiled kernels are cached (so a run will not start by compiling).

    Looks where numba caches: ``NUMBA_CACHE_DIR`` when set, else the package's
    ``__pycache__`` folders.
    """
    where = os.environ.get("NUMBA_CACHE_DIR")
    root = Path(where) if where else Path(package_dir or Path(__file__).parent)
    return next(root.rglob("*.nbi"), None) is not None


class CompileProgress:
    """Report the first compilation of the package's kernels while it happens.

    A context manager around work that may compile kernels: it listens to
    numba's compile events and, for the package's own kernels (those compiled
    at the top level, not the ones compiled inside them), writes one line that
    it updates in place on a terminal (``compiling ... 12 kernels, 6 s``) and,
    at the end, how many kernels took how long.  On a stream that is not a
    terminal only the final line is written.  Nothing is written when nothing
    was compiled.

    Parameters
    ----------
    stream : text stream
        Where to write (the command line passes ``sys.stderr``).
    """

    def __init__(self, stream):
        self.stream = stream
        self.count = 0
        self.seconds = 0.0
        self._depth = 0
        self._start = 0.0
        self._tty = bool(getattr(stream, "isatty", lambda: False)())

    def __enter__(self):
        from numba.core import event

        progress = self

        class _Listener(event.Listener):
            def on_start(self, ev):
                if progress._depth == 0:
                    progress._start = time.perf_counter()
                progress._depth += 1

            def on_end(self, ev):
                progress._depth -= 1
                if progress._depth == 0:
                    progress.count += 1
                    progress.seconds += time.perf_counter() - progress._start
                    if progress._tty:
                        progress.stream.write(f"\r  compiled {progress._kernels()}, "
                                              f"{progress.seconds:.0f} s ")
                        progress.stream.flush()

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        return self

    def _kernels(self) -> str:
        return f"{self.count} kernel" + ("s" if self.count != 1 else "")

    def __exit__(self, *exc):
        from numba.core import event
        event.unregister("numba:compile", self._listener)
        if self.count and exc[0] is not None:       # an error follows: end the line only
            if self._tty:
                self.stream.write("\n")
        elif self.count:
            end = "\r" if self._tty else ""
            self.stream.write(f"{end}  compiled {self._kernels()} in {self.seconds:.1f} s; "
                              "later runs load them from the cache\n")
            self.stream.flush()
        return False


def as_floats(*args) -> list[np.ndarray]:
    """Arguments as float arrays: a compiled ufunc then needs one signature only."""
    return [np.asarray(a, dtype=float) for a in args]
