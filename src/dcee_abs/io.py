"""Writing results: every file goes to a temporary name first, then is renamed."""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .errors import InputError


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path beside ``path``; rename it to ``path`` on success."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def prepare_out_dir(path) -> Path:
    """Create ``path`` if needed and check that files can be written in it."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-test."):
            pass
    except OSError as exc:
        raise InputError(f"cannot write to output directory {str(path)!r}: "
                         f"{exc.strerror or exc}") from None
    return out


def write_json(obj, path: Path) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, default=jsonable) + "\n")


def write_timeseries(result, path: Path, fmt: str = "csv") -> None:
    """Time series of a run as CSV (header: name [unit]) or Parquet."""
    from .simulation import SIGNAL_UNITS
    names = list(result.signals)
    if fmt == "csv":
        header = ",".join(f"{n} [{SIGNAL_UNITS.get(n, '-')}]" for n in names)
        data = np.column_stack([result.signals[n] for n in names])
        with atomic_path(path) as tmp:
            np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.10g")
    elif fmt == "parquet":
        frame = result.to_pandas().reset_index()
        with atomic_path(path) as tmp:
            frame.to_parquet(tmp, index=False)
    else:
        raise InputError(f"unknown time-series format {fmt!r}: use csv or parquet")


def save_figure(fig, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=Path(path).suffix.lstrip("."), dpi=120)


def jsonable(x):
    """A numpy value as plain Python for :func:`json.dumps` (its ``default``): a
    scalar (float, int, bool) as its item, an array as a list."""
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
