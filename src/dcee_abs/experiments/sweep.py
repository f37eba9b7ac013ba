"""Monte Carlo campaigns: a TOML grid of runs, local processes or a Dask cluster.

Campaign file (all top-level keys; ``docs/campaign.example.toml`` is a full example)::

    controllers = ["dcee", "csp", "bisection", "oracle"]
    surfaces    = ["dry", "wet", "snow", "8,1.5,0.9,-1", "dry->wet@0.5s", "dry->wet@9m"]
    speeds      = [10.0, 20.0]            # initial speeds [m/s]
    seeds       = [0, 1, 2]
    t_max       = 30.0                    # optional: longest run [s]
    timeseries  = false                   # optional: also write each run's time series

    [settings.dcee]                       # optional: keyword settings per controller
    particles = 1000

Optional keys for a real car's brake and sensors and their faults (SPEC 12),
each a list that joins the grid, in the text of the command line::

    actuators     = ["ideal", "hydraulic", "hydraulic:tau=0.02"]        # --actuator
    wheel_sensors = ["gaussian", "toothed:teeth=48"]                    # --wheel-sensor
    body_speed    = [true, false]                                       # --no-body-speed
    faults        = ["none", "bias:U:+10%@0", "stuck:omega_f@0.3 nan:U@0.5+0.1"]
    brakes        = ["front", "all"]                                    # --brakes

A ``faults`` entry is one run's faults, separated by spaces (``none``: no fault).

A surface is any road of the road grammar (:mod:`dcee_abs.road.grammar`): a
preset, ``B,C,D,E``, a change ``A->B@Ts`` (in time, seconds) or ``A->B@Xm`` (in
distance travelled by the front axle, metres), or a chain such as
``dry->wet@0.5s->snow@1.5s``; the same validator as ``dcee-abs run --surface``.

Seeds: the cell with seed ``s`` runs with ``numpy.random.SeedSequence(s)``, which
:func:`~dcee_abs.simulate` spawns into its sensor, estimator and controller
streams.  A cell's result therefore depends only on its own settings, never on
which worker ran it or in what order; every controller of one seed sees the
same sensor noise (common random numbers); and a row is reproduced exactly by
``dcee-abs run --seed s`` with the same settings.

Output in ``--out DIR``: ``runs/<cell>.json`` written atomically as each run
finishes (a crash or Ctrl-C loses only the runs in flight; starting again skips
what is there), then ``runs.parquet`` with one row per run (every metric of
``run --json``, the estimator's figures flattened as ``estimator.*`` (and
the fault handling's as ``fault_handling.*``), and the
cell's settings).  With ``timeseries = true``, ``timeseries/<cell>.parquet``.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
import time
import tomllib
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..control import CONTROLLERS, make_controller
from ..errors import InputError
from ..io import atomic_path
from ..road import parse_road
from .common import interruptible_pool

KEYS = {"controllers", "surfaces", "speeds", "seeds", "t_max", "timeseries", "settings",
        "actuators", "wheel_sensors", "body_speed", "faults", "brakes"}


@dataclass(frozen=True)
class Cell:
    """One run of a campaign."""

    controller: str
    surface: str
    speed: float
    seed: int
    settings: tuple = ()
    t_max: float | None = None
    timeseries: bool = False
    actuator: str = "ideal"
    wheel_sensor: str = "gaussian"
    body_speed: bool = True
    faults: tuple = ()
    brakes: str = "front"

    @property
    def case(self) -> str:
        """The brake, sensors and faults in one line (empty for the paper's car)."""
        parts = [] if self.brakes == "front" else ["all brakes"]
        parts += [] if self.actuator == "ideal" else [self.actuator]
        parts += [] if self.wheel_sensor == "gaussian" else [self.wheel_sensor]
        parts += [] if self.body_speed else ["no body speed"]
        return ", ".join(parts + list(self.faults))

    @property
    def key(self) -> str:
        """A stable file name: readable parts and a hash of everything."""
        parts = [self.controller, self.surface, self.speed, self.seed,
                 list(map(list, self.settings)), self.t_max]
        if self.case:                    # (the paper's car keeps the keys it always had)
            parts.append([self.actuator, self.wheel_sensor, self.body_speed, list(self.faults)]
                         + ([] if self.brakes == "front" else [self.brakes]))
        text = json.dumps(parts, sort_keys=True)
        digest = hashlib.sha1(text.encode()).hexdigest()[:10]
        slug = re.sub(r"[^A-Za-z0-9.]+", "_", self.surface).strip("_")
        return f"{self.controller}-{slug}-{self.speed:g}-{self.seed}-{digest}"


@dataclass(frozen=True)
class Campaign:
    """A validated campaign: its cells in a fixed order."""

    cells: tuple[Cell, ...]
    source: dict = field(default_factory=dict)
    duplicates: int = 0


def _fail(key, value, why):
    raise InputError(f"campaign key {key!r} = {value!r}: {why}")


def _sampled_surfaces(spec: dict) -> list[str]:
    """The surfaces of ``{ sample = N, seed = S, from = NAME }``: ``N`` draws from the
    named distribution (:data:`~dcee_abs.road.surfaces.DISTRIBUTIONS`) with
    ``numpy.random.default_rng(S)``, each as its ``B,C,D,E`` text."""
    from ..road.surfaces import DISTRIBUTIONS
    known = {"sample", "seed", "from"}
    for key in spec:
        if key not in known:
            _fail("surfaces", spec, f"unknown key {key!r} in a sample table (known: "
                                    f"{', '.join(sorted(known))})")
    n, seed, name = spec.get("sample"), spec.get("seed", 0), spec.get("from", "world")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 100_000:
        _fail("surfaces", spec, f"sample = {n!r} must be an integer from 1 to 100000")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        _fail("surfaces", spec, f"seed = {seed!r} must be an integer >= 0")
    if name not in DISTRIBUTIONS:
        _fail("surfaces", spec, f"from = {name!r} is not a distribution (known: "
                                f"{', '.join(sorted(DISTRIBUTIONS))})")
    return [s.name for s in DISTRIBUTIONS[name].sample(n, np.random.default_rng(seed))]


def _cars(data: dict) -> list[tuple]:
    """``(actuator, wheel sensor, body speed, faults, brakes)`` of every combination the
    campaign's optional keys ask for, each checked as the command line checks it."""
    from ..faults import parse_fault
    from ..sensors import make_sensors
    from ..vehicle.actuator import parse_actuator

    def listed(key, default):
        value = data.get(key, default)
        value = value if isinstance(value, list) else [value]
        if not value:
            _fail(key, value, "must be a non-empty list")
        return value

    actuators = listed("actuators", ["ideal"])
    for a in actuators:
        if not isinstance(a, str):
            _fail("actuators", a, "must be a brake's text, e.g. ideal or hydraulic:tau=0.01")
        try:
            parse_actuator(a)
        except InputError as exc:
            _fail("actuators", a, str(exc))
    wheels = listed("wheel_sensors", ["gaussian"])
    for w in wheels:
        try:
            make_sensors(w)
        except InputError as exc:
            _fail("wheel_sensors", w, str(exc))
    bodies = listed("body_speed", [True])
    for b in bodies:
        if not isinstance(b, bool):
            _fail("body_speed", b, "must be true or false (or a list of them)")
    fault_sets = []
    for f in listed("faults", ["none"]):
        if not isinstance(f, str):
            _fail("faults", f, "must be a string of faults separated by spaces, or none")
        items = () if f.strip() in ("", "none") else tuple(f.split())
        for item in items:
            try:
                parse_fault(item)
            except InputError as exc:
                _fail("faults", f, str(exc))
        fault_sets.append(items)
    brakes = listed("brakes", ["front"])
    for b in brakes:
        if b not in ("front", "all"):
            _fail("brakes", b, "must be front or all")
    return [(a, w, b, f, k) for a in actuators for w in wheels for b in dict.fromkeys(bodies)
            for f in dict.fromkeys(fault_sets) for k in dict.fromkeys(brakes)]


def load_campaign(path) -> Campaign:
    """Read and validate a campaign file.

    Raises
    ------
    InputError
        Naming the bad key and value.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"campaign file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise InputError(f"campaign file {str(path)!r} is a directory") from None
    except UnicodeDecodeError:
        raise InputError(f"campaign file {str(path)!r} is not a text file") from None
    except OSError as exc:
        raise InputError(f"campaign file {str(path)!r} cannot be read: "
                         f"{exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"campaign file {str(path)!r} is not valid TOML: {exc}") from None
    for key in data:
        if key not in KEYS:
            _fail(key, data[key], f"unknown key (known: {', '.join(sorted(KEYS))})")
    for key in ("controllers", "surfaces", "speeds", "seeds"):
        if key not in data:
            raise InputError(f"campaign key {key!r} is missing")
        if not isinstance(data[key], list) or not data[key]:
            _fail(key, data[key], "must be a non-empty list")
    for c in data["controllers"]:
        if not isinstance(c, str) or c not in CONTROLLERS:
            _fail("controllers", c, f"unknown controller (known: {', '.join(sorted(CONTROLLERS))})")
    surfaces = []
    for s in data["surfaces"]:
        if isinstance(s, dict):
            surfaces += _sampled_surfaces(s)
            continue
        if not isinstance(s, str):
            _fail("surfaces", s, "must be a road string or a table { sample = N, seed = S, "
                                 "from = NAME }")
        try:
            parse_road(s)
        except InputError as exc:
            _fail("surfaces", s, str(exc))
        surfaces.append(s)
    data = {**data, "surfaces": surfaces}
    for v in data["speeds"]:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            _fail("speeds", v, "speeds must be numbers > 0 [m/s]")
    for s in data["seeds"]:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            _fail("seeds", s, "seeds must be integers >= 0")
    t_max = data.get("t_max")
    if t_max is not None and (isinstance(t_max, bool) or not isinstance(t_max, (int, float))
                              or not (t_max > 0 and math.isfinite(t_max))):
        _fail("t_max", t_max, "must be a finite number > 0 [s]")
    timeseries = data.get("timeseries", False)
    if not isinstance(timeseries, bool):
        _fail("timeseries", timeseries, "must be true or false")
    settings = data.get("settings", {})
    if not isinstance(settings, dict):
        _fail("settings", settings, "must be a table of tables, one per controller")
    for c, kw in settings.items():
        if c not in data["controllers"]:
            _fail(f"settings.{c}", kw, "not one of the campaign's controllers")
        if not isinstance(kw, dict):
            _fail(f"settings.{c}", kw, "must be a table of keyword settings")
        try:
            make_controller(c, **kw)
        except InputError as exc:
            _fail(f"settings.{c}", kw, str(exc))
    cars = _cars(data)
    grid = [Cell(c, s, float(v), int(seed), tuple(sorted(settings.get(c, {}).items())),
                 None if t_max is None else float(t_max), timeseries, *car)
            for c in data["controllers"] for s in data["surfaces"] for v in data["speeds"]
            for car in cars for seed in data["seeds"]]
    cells = tuple({c.key: c for c in grid}.values())        # a cell listed twice runs once
    return Campaign(cells, data, duplicates=len(grid) - len(cells))


def run_cell(cell: Cell) -> dict:
    """Run one cell; return its flat row (and the time series if asked).

    A cell that fails (the controller raises, the plant diverges, a setting the
    validation let through) becomes a row with ``error`` set and ``stopped``
    false, so that the campaign goes on and the failure is counted, not lost.
    """
    from .. import simulate
    from ..faults import FaultySensors
    from ..sensors import make_sensors
    row = {"cell": cell.key, "cell_controller": cell.controller, "cell_surface": cell.surface,
           "cell_speed_mps": cell.speed, "cell_seed": cell.seed,
           "cell_settings": json.dumps(dict(cell.settings), sort_keys=True),
           "cell_case": cell.case, "error": ""}
    try:
        controller = make_controller(cell.controller, **dict(cell.settings))
        sensors = make_sensors(cell.wheel_sensor, body_speed=cell.body_speed)
        if cell.faults:
            sensors = FaultySensors(sensors, list(cell.faults))
        r = simulate(controller, parse_road(cell.surface), cell.speed,
                     seed=np.random.SeedSequence(cell.seed), t_max=cell.t_max,
                     actuator=cell.actuator, sensors=sensors, brakes=cell.brakes)
    except Exception as exc:                      # noqa: BLE001 - recorded, not hidden
        row.update(stopped=False, error=f"{type(exc).__name__}: {exc}")
        return {"row": row}
    summary = r.summary()
    estimator = summary.pop("estimator", None) or {}
    faults = summary.pop("fault_handling", None) or {}
    row.update(summary)
    for k, v in estimator.items():
        row[f"estimator.{k}"] = json.dumps(v) if isinstance(v, list) else v
    for k, v in faults.items():
        row[f"fault_handling.{k}"] = v
    out = {"row": row}
    if cell.timeseries:
        out["timeseries"] = {k: v.tolist() for k, v in r.signals.items()}
    return out


def _checksum(row: dict) -> str:
    return hashlib.sha256(json.dumps(row, sort_keys=True, default=float).encode()).hexdigest()


def _save(out: Path, cell: Cell, result: dict) -> None:
    if "timeseries" in result:
        import pandas as pd
        (out / "timeseries").mkdir(exist_ok=True)
        with atomic_path(out / "timeseries" / f"{cell.key}.parquet") as tmp:
            pd.DataFrame(result["timeseries"]).to_parquet(tmp, index=False)
    row = json.loads(json.dumps(result["row"], default=float))
    record = {"cell": cell.key, "sha256": _checksum(row), "row": row}
    with atomic_path(out / "runs" / f"{cell.key}.json") as tmp:
        tmp.write_text(json.dumps(record))


def read_record(path: Path, key: str | None = None) -> dict | None:
    """The row of a saved run, or None when the file is not a whole, unaltered record
    (of cell ``key``, when given)."""
    try:
        record = json.loads(path.read_text())
        row = record["row"]
        ok = (isinstance(row, dict) and record["sha256"] == _checksum(row)
              and row.get("cell") == record["cell"] and (key is None or record["cell"] == key))
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return row if ok else None


def _done(out: Path, cell: Cell, log) -> bool:
    """Whether ``cell`` has a verified record (and its time series when asked)."""
    path = out / "runs" / f"{cell.key}.json"
    if not path.exists():
        return False
    if read_record(path, cell.key) is None:
        log(f"sweep: warning: {path} is not a whole record of this cell: running it again")
        path.unlink()
        return False
    if cell.timeseries and not (out / "timeseries" / f"{cell.key}.parquet").exists():
        return False
    return True


def _require_pandas():
    try:
        import pandas  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError:
        raise InputError("sweep writes Parquet: pip install 'dcee-abs[data]'") from None


class _Progress:
    def __init__(self, total: int, done: int, stream=None):
        self.total, self.done, self.start_done = total, done, done
        self.t0 = time.time()
        self.stream = stream if stream is not None else sys.stderr   # the one in use now

    def tick(self, n=1):
        self.done += n
        ran = self.done - self.start_done
        elapsed = time.time() - self.t0
        left = elapsed / ran * (self.total - self.done) if ran else float("nan")
        bar = "#" * int(30 * self.done / max(self.total, 1))
        self.stream.write(f"\r[{bar:<30}] {self.done}/{self.total} runs, {elapsed:.0f} s, "
                          f"about {left:.0f} s left  ")
        self.stream.flush()


def run_campaign(campaign: Campaign, out, workers: int = 1, scheduler: str | None = None,
                 log=lambda msg: print(msg, file=sys.stderr)) -> Path:
    """Run every cell not yet done; write ``runs.parquet``; return its path."""
    _require_pandas()
    out = Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    _claim(out, campaign)
    todo = [c for c in campaign.cells if not _done(out, c, log)]
    done = len(campaign.cells) - len(todo)
    log(f"sweep: {len(campaign.cells)} runs, {done} already done, {len(todo)} to run"
        + (f" on {scheduler}" if scheduler else f" on {workers} local worker(s)"))
    progress = _Progress(len(campaign.cells), done)
    try:
        if todo:
            if scheduler:
                _run_dask(todo, out, scheduler, progress)
            else:
                _run_local(todo, out, workers, progress)
    except KeyboardInterrupt:
        n = len(list((out / "runs").glob("*.json")))
        sys.stderr.write("\n")
        log(f"sweep: interrupted: {n} of {len(campaign.cells)} runs saved in {out}; "
            "run the same command again to finish")
        raise
    sys.stderr.write("\n")
    return consolidate(out, campaign)


def _claim(out: Path, campaign: Campaign) -> None:
    """A results directory belongs to one campaign and one version of dcee-abs:
    ``campaign.json`` names its cells' digest and the version that ran them; another
    campaign, or a resume by another version (whose defaults may differ), is refused."""
    from .. import __version__
    digest = hashlib.sha256("\n".join(c.key for c in campaign.cells).encode()).hexdigest()
    manifest = out / "campaign.json"
    if manifest.exists():
        try:
            held = json.loads(manifest.read_text())
            held_digest, held_version = held.get("digest"), held.get("version", "before 0.9.0")
        except (OSError, ValueError, AttributeError):
            held_digest = held_version = None
        if held_digest != digest:
            raise InputError(f"{str(out)!r} holds the results of another campaign "
                             f"({manifest}): give this one its own --out")
        if held_version != __version__:
            raise InputError(f"{str(out)!r} holds runs made by dcee-abs {held_version}, and "
                             f"this is {__version__}: give this campaign its own --out")
        return
    with atomic_path(manifest) as tmp:
        tmp.write_text(json.dumps({"digest": digest, "cells": len(campaign.cells),
                                   "version": __version__}) + "\n")


def _run_local(todo, out, workers, progress):
    # Ctrl-C (or a failure): the runs in flight are dropped at once, not waited for
    with interruptible_pool(workers) as pool:
        pending = {pool.submit(run_cell, c): c for c in todo}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                _save(out, pending.pop(f), f.result())
                progress.tick()


def _run_dask(todo, out, address, progress):
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise InputError("--scheduler needs Dask: pip install 'dcee-abs[dask]'") from None
    try:
        client = Client(address, timeout="10s")
    except OSError as exc:
        raise InputError(f"cannot reach the Dask scheduler at {address!r}: {exc}") from None
    try:
        futures = {client.submit(run_cell, c, pure=False, key=f"dcee-abs-{c.key}"): c for c in todo}
        for f in as_completed(futures):
            _save(out, futures[f], f.result())
            progress.tick()
    finally:
        client.close()


def consolidate(out, campaign: Campaign | None = None) -> Path:
    """Gather ``runs/*.json`` into ``runs.parquet`` (campaign order when given)."""
    import pandas as pd
    out = Path(out)
    rows = {}
    for p in sorted((out / "runs").glob("*.json")):
        row = read_record(p, p.stem)
        if row is None:
            print(f"sweep: warning: {p} is not a whole record: left out of runs.parquet "
                  "(run the sweep again to redo it)", file=sys.stderr)
            continue
        rows[row["cell"]] = row
    if campaign is not None:
        order = [c.key for c in campaign.cells if c.key in rows]
    else:
        order = sorted(rows)
    frame = pd.DataFrame([rows[k] for k in order])
    with atomic_path(out / "runs.parquet") as tmp:
        frame.to_parquet(tmp, index=False)
    return out / "runs.parquet"


def sweep_report(out) -> list[Path]:
    """Summary table and distance-ratio distributions of a finished sweep."""
    _require_pandas()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    from ..io import save_figure
    from .common import table

    out = Path(out)
    path = out / "runs.parquet"
    if not path.exists():
        if not (out / "runs").is_dir():
            raise InputError(f"{str(out)!r} holds no sweep (no runs.parquet, no runs/)")
        consolidate(out)
    try:
        df = pd.read_parquet(path)
    except Exception as exc:                      # noqa: BLE001 - a damaged file, said so
        raise InputError(f"{str(path)!r} cannot be read ({type(exc).__name__}): run the sweep "
                         "again to rebuild it") from None
    if df.empty:
        raise InputError(f"{str(out)!r} holds no finished runs yet")
    error = df["error"].fillna("").astype(str) if "error" in df else pd.Series("", index=df.index)
    stopped = df["stopped"].fillna(False).astype(bool) if "stopped" in df else ~error.astype(bool)
    rows = []
    cases = "cell_case" in df and bool((df["cell_case"].fillna("") != "").any())
    if cases:                          # brakes, sensors or faults vary: one group each
        df["cell_case"] = df["cell_case"].fillna("").replace("", "paper's car")
    keys = ["cell_controller", "cell_surface", *(["cell_case"] if cases else [])]
    for group, g in df.groupby(keys, sort=False):
        c, s, case = group[0], group[1], list(group[2:])
        ok = stopped[g.index] & (error[g.index] == "")
        ratio = g["distance_ratio"][ok].astype(float)
        failed = int((error[g.index] != "").sum())
        not_stopped = int((~stopped[g.index] & (error[g.index] == "")).sum())
        # A run that did not stop (or failed) is the worst of its group, never left out.
        worst = "inf (did not stop)" if not_stopped or failed else f"{ratio.max():.4f}"
        lock = g["wheel_lock_s"].astype(float) if "wheel_lock_s" in g else pd.Series(dtype=float)
        longest = (g["wheel_lock_longest_s"].astype(float) if "wheel_lock_longest_s" in g
                   else pd.Series(dtype=float))
        rows.append([c, s, *case, len(g), int(ok.sum()), not_stopped, failed,
                     f"{ratio.mean():.4f}" if ratio.size else "-",
                     f"{ratio.std(ddof=0):.4f}" if ratio.size else "-", worst,
                     f"{lock.max():.3f}" if lock.notna().any() else "-",
                     f"{longest.max():.3f}" if longest.notna().any() else "-",
                     f"{g['stop_distance_m'][ok].astype(float).mean():.2f}" if ok.any() else "-"])
    n_failed, n_not = int((error != "").sum()), int((~stopped & (error == "")).sum())
    lines = [f"# Sweep report: {out}", "",
             f"{len(df)} runs: {len(df) - n_failed - n_not} stopped, {n_not} did not stop, "
             f"{n_failed} failed. Ratio mean and sd over the runs that stopped; a group with a "
             "run that did not stop or failed has the worst ratio inf.", "",
             table(["controller", "surface", *(["brake, sensors, faults"] if cases else []),
                    "runs", "stopped", "did not stop", "failed",
                    "ratio mean", "ratio sd", "ratio worst", "lock s worst",
                    "longest lock s worst", "distance m mean"], rows), ""]
    if n_failed:
        lines += ["Failed runs:", ""] + [f"- `{k}`: {e}" for k, e in
                                           zip(df["cell"][error != ""], error[error != ""])] + [""]
    report = out / "summary.md"
    try:
        with atomic_path(report) as tmp:
            tmp.write_text("\n".join(lines))
    except OSError as exc:
        raise InputError(f"cannot write the report into {str(out)!r}: "
                         f"{exc.strerror or exc}") from None
    surfaces = list(dict.fromkeys(df["cell_surface"]))
    controllers = list(dict.fromkeys(df["cell_controller"]))
    fig, axes = plt.subplots(1, len(surfaces), figsize=(4 * len(surfaces), 4),
                             constrained_layout=True, squeeze=False)
    for ax, s in zip(axes[0], surfaces):
        data = [df[(df.cell_surface == s) & (df.cell_controller == c) & stopped]
                ["distance_ratio"].astype(float).dropna() for c in controllers]
        ax.boxplot(data, tick_labels=controllers)
        ax.set_title(s)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].set_ylabel("stop distance / bound [-]")
    png = out / "ratio_distributions.png"
    save_figure(fig, png)
    plt.close(fig)
    print("\n".join(lines))
    return [report, png]
