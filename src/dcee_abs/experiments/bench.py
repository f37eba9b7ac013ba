"""``dcee-abs bench``: how fast the controller, the plant and a whole stop are.

Measured in this process, one thread (the BLAS/OpenMP pools are pinned to one
thread before numpy loads when run through the command line), after warm-up:

* DCEE controller step (filter included), median / 99th percentile / max, at
  each particle count, over the steps of a 20 m/s dry stop in closed loop
  (the first 50 steps are the warm-up and are left out);
* the plant alone: simulated seconds per wall second (RK4, 0.1 ms sub-steps);
* one 20 m/s dry stop with DCEE at its defaults as a new process (interpreter
  start and imports included);
* peak resident memory of this process.
"""

from __future__ import annotations

import json
import os
import platform
import resource
import subprocess
import sys
import time

import numpy as np

WARMUP_STEPS = 50
PARTICLES = (250, 500, 1000, 2000, 4000)


def controller_step_times(particles: int, v0: float = 20.0, seed: int = 0) -> dict:
    """Step-time figures of DCEE at ``particles`` over one closed-loop dry stop [us]."""
    from .. import simulate
    from ..control.dcee import DCEEController
    r = simulate(DCEEController(particles=particles), "dry", v0, seed=seed)
    us = r.step_us[WARMUP_STEPS:]
    return {"particles": particles, "steps": int(us.size), "median_us": float(np.median(us)),
            "p99_us": float(np.percentile(us, 99)), "max_us": float(us.max()),
            "distance_ratio": r.metrics.distance_ratio}


def plant_speed(seconds: float = 1.0) -> float:
    """Simulated seconds per wall second of the 7-DOF plant under constant braking."""
    from ..road import DRY, UniformRoad
    from ..vehicle import SevenDofPlant, jaguar_xj
    plant = SevenDofPlant(jaguar_xj(), UniformRoad(DRY))
    s = plant.initial_state(30.0)
    for _ in range(20):                                   # warm-up
        s = plant.step(0.0, s, 1500.0, 1e-3)
    n = int(seconds / 1e-3)
    t0 = time.perf_counter()
    for k in range(n):
        s = plant.step(k * 1e-3, s, 1500.0, 1e-3)
    return seconds / (time.perf_counter() - t0)


def full_stop_wall_time() -> float:
    """Wall time of ``dcee-abs run --controller dcee --json`` as a new process [s]."""
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "dcee_abs.cli", "run", "--controller", "dcee",
                    "--surface", "dry", "--json"], check=True, capture_output=True, env=env)
    return time.perf_counter() - t0


def machine() -> dict:
    return {"python": platform.python_version(), "numpy": np.__version__,
            "machine": platform.machine(), "processor": platform.processor() or "?",
            "cpus": os.cpu_count(), "system": platform.platform()}


def run_bench(particles=PARTICLES, log=lambda msg: print(msg, file=sys.stderr)) -> dict:
    from ..control.dcee import DCEEController
    default = DCEEController().particles
    counts = sorted(set(particles) | {default})
    out = {"machine": machine(), "threads": 1, "default_particles": default, "controller": []}
    for n in counts:
        log(f"bench: DCEE at {n} particles ...")
        out["controller"].append(controller_step_times(n))
    log("bench: plant ...")
    out["plant_sim_s_per_wall_s"] = plant_speed()
    log("bench: one 20 m/s dry stop with DCEE as a new process ...")
    out["dcee_stop_new_process_s"] = full_stop_wall_time()
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


def format_bench(b: dict) -> str:
    from .common import table
    m = b["machine"]
    rows = [[c["particles"] if c["particles"] != b["default_particles"]
             else f"{c['particles']} (default)", f"{c['median_us']:.0f}", f"{c['p99_us']:.0f}",
             f"{c['max_us']:.0f}", c["steps"]] for c in b["controller"]]
    return "\n".join([
        f"machine: {m['system']}, {m['cpus']} cpus, Python {m['python']}, numpy {m['numpy']}; "
        "one thread",
        "", "DCEE controller step (filter included), 20 m/s dry stop, after 50 warm-up steps:", "",
        table(["particles", "median us", "p99 us", "max us", "steps"], rows), "",
        f"plant: {b['plant_sim_s_per_wall_s']:.2f} simulated s per wall s",
        f"one 20 m/s dry stop with DCEE, new process: {b['dcee_stop_new_process_s']:.1f} s",
        f"peak memory: {b['peak_rss_mb']:.0f} MB"])


def main(as_json: bool = False) -> int:
    b = run_bench()
    print(json.dumps(b) if as_json else format_bench(b))
    return 0
