"""``dcee-abs bench``: how fast the controller, the plant and a whole stop are.

Measured in this process, one thread (the BLAS/OpenMP pools are pinned to one
thread before numpy loads when run through the command line), after warm-up:

* DCEE controller step (filter included), median / 99th percentile / max and
  the share of steps over 1 ms, at each particle count, over the steps of a
  20 m/s dry stop in closed loop, after a short warm-up stop at the same count
  (which loads the compiled kernels and runs every code path once) and
  without the first 50 steps;
* the plant alone: simulated seconds per wall second (RK4, 0.1 ms sub-steps);
* one 20 m/s dry stop with DCEE at its defaults as a new process (interpreter
  start, imports and loading the cached kernels included; median of three),
  and the same with an empty kernel cache (every kernel compiled: the cost of
  the very first run after installing);
* peak resident memory of this process.
"""

from __future__ import annotations

import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

WARMUP_STEPS = 50
PARTICLES = (250, 500, 1000, 2000, 4000)


def controller_step_times(particles: int, v0: float = 20.0, seed: int = 0,
                          actuator: str = "ideal") -> dict:
    """Step-time figures of DCEE at ``particles`` over one closed-loop dry stop [us],
    with the brake ``actuator`` (told to DCEE, its default)."""
    from .. import simulate
    from ..control.dcee import DCEEController
    simulate(DCEEController(particles=particles), "dry", min(v0, 5.0), seed=seed + 1,
             actuator=actuator)
    r = simulate(DCEEController(particles=particles), "dry", v0, seed=seed, actuator=actuator)
    us = r.step_us[WARMUP_STEPS:]
    return {"particles": particles, "steps": int(us.size), "median_us": float(np.median(us)),
            "p99_us": float(np.percentile(us, 99)), "max_us": float(us.max()),
            "over_1ms": float(np.mean(us > 1000.0)), "distance_ratio": r.metrics.distance_ratio}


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


def full_stop_wall_time(cold: bool = False) -> float:
    """Wall time of ``dcee-abs run --controller dcee --json`` as a new process [s].

    ``cold``: with an empty numba cache (a temporary ``NUMBA_CACHE_DIR``), so
    every kernel is compiled, as on the first run after installing.
    """
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    with tempfile.TemporaryDirectory() as cache:
        if cold:
            env["NUMBA_CACHE_DIR"] = cache
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "dcee_abs.cli", "run", "--controller", "dcee",
                        "--surface", "dry", "--json"], check=True, capture_output=True, env=env)
        return time.perf_counter() - t0


def reference_us(reps: int = 50) -> float:
    """Median time of a fixed numpy workload, 28 000 normal draws [us].

    Not ours to speed up: it says how fast the machine is while the bench runs,
    so that a run on a busy or throttled machine can be told apart.
    """
    rng = np.random.default_rng(0)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        rng.standard_normal(28_000)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


def machine() -> dict:
    from importlib.metadata import version

    from llvmlite import binding
    features = binding.get_host_cpu_features()
    simd = [f for f in ("avx512f", "avx2", "sse4.2") if features.get(f)]
    return {"python": platform.python_version(), "numpy": np.__version__,
            "numba": version("numba"), "machine": platform.machine(),
            "processor": platform.processor() or "?", "cpu": binding.get_host_cpu_name(),
            "simd": simd[0] if simd else "?", "cpus": os.cpu_count(),
            "system": platform.platform()}


def run_bench(particles=PARTICLES, log=lambda msg: print(msg, file=sys.stderr),
              actuator: str = "ideal") -> dict:
    from ..control.dcee import DCEEController
    from ..vehicle.actuator import parse_actuator
    default = DCEEController().particles
    counts = sorted(set(particles) | {default})
    out = {"machine": machine(), "threads": 1, "default_particles": default, "controller": [],
           "actuator": parse_actuator(actuator).describe()}
    out["reference_us_before"] = reference_us()
    for n in counts:
        log(f"bench: DCEE at {n} particles ...")
        out["controller"].append(controller_step_times(n, actuator=actuator))
    out["reference_us_after"] = reference_us()
    log("bench: plant ...")
    out["plant_sim_s_per_wall_s"] = plant_speed()
    log("bench: one 20 m/s dry stop with DCEE as a new process (3 times) ...")
    out["dcee_stop_new_process_s"] = float(np.median([full_stop_wall_time() for _ in range(3)]))
    log("bench: the same with an empty kernel cache ...")
    out["dcee_stop_cold_cache_s"] = full_stop_wall_time(cold=True)
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


def format_bench(b: dict) -> str:
    from .common import table
    m = b["machine"]
    rows = [[c["particles"] if c["particles"] != b["default_particles"]
             else f"{c['particles']} (default)", f"{c['median_us']:.0f}", f"{c['p99_us']:.0f}",
             f"{c['max_us']:.0f}", f"{100 * c.get('over_1ms', float('nan')):.1f}", c["steps"]]
            for c in b["controller"]]
    return "\n".join([
        f"machine: {m['system']}, {m.get('cpu', '?')} ({m.get('simd', '?')}), {m['cpus']} cpus, "
        f"Python {m['python']}, numpy {m['numpy']}, numba {m.get('numba', '?')}; one thread",
        "", "DCEE controller step (filter included), 20 m/s dry stop, brake "
        f"{b.get('actuator', 'ideal')}, after a warm-up stop and 50 steps:", "",
        table(["particles", "median us", "p99 us", "max us", "% over 1 ms", "steps"], rows), "",
        f"machine speed check (28 000 numpy normal draws, before / after the controller runs): "
        f"{b.get('reference_us_before', float('nan')):.0f} / "
        f"{b.get('reference_us_after', float('nan')):.0f} us",
        f"plant: {b['plant_sim_s_per_wall_s']:.1f} simulated s per wall s",
        f"one 20 m/s dry stop with DCEE, new process: {b['dcee_stop_new_process_s']:.2f} s "
        f"(kernels cached; {b.get('dcee_stop_cold_cache_s', float('nan')):.1f} s with an empty "
        "cache)",
        f"peak memory: {b['peak_rss_mb']:.0f} MB"])


def main(as_json: bool = False, actuator: str = "ideal") -> int:
    b = run_bench(actuator=actuator)
    print(json.dumps(b) if as_json else format_bench(b))
    return 0
