"""The closed loop: plant, sensors, controller, plant, every control period.

:func:`simulate` runs one straight-line stop and returns a
:class:`SimulationResult` with named time series, the SPEC 8 metrics and the
analytic bound.  Each period ``k`` (``t_k = k dt``):

1. the sensors measure the plant state at ``t_k`` (their own random stream);
2. the controller turns the measurement into a torque ``u_k``, clipped to
   ``[0, u_max]`` (its step is timed);
3. the plant integrates over ``[t_k, t_k + dt]`` with ``u_k`` held.

The run ends when the body speed falls to ``v_stop`` (the crossing is
interpolated within the period) or at ``t_max``.

Seeds: one integer (or :class:`numpy.random.SeedSequence`) seeds the run; it is
spawned into independent children for the sensors, the estimator and the
controller, in that order, so one seed reproduces a run bit for bit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .control.base import ControlContext, Controller, Measurement, TruthSnapshot
from .errors import InputError
from .metrics import (BrakingBound, RunMetrics, compute_metrics, estimator_metrics,
                      stopping_bound)
from .road.schedule import as_road
from .sensors import SpeedSensors
from .vehicle.params import VehicleParams
from .vehicle.plant import SevenDofPlant, StateIndex

#: Speed at which a run counts as stopped [m/s].
V_STOP = 0.5
#: Control period [s].
DT = 1e-3

#: Logged signals and their units.
SIGNAL_UNITS: dict[str, str] = {
    "time": "s",
    "x": "m",                 # travel of the body origin
    "U": "m/s",               # body longitudinal speed
    "V_front": "m/s",         # ground speed at the front contact patches
    "omega_front": "rad/s",
    "omega_rear": "rad/s",
    "kappa_front": "-",
    "kappa_rear": "-",
    "Fz_front": "N",          # axle totals (two tyres)
    "Fz_rear": "N",
    "Fx_front": "N",
    "Fx_rear": "N",
    "peak_front": "N",        # mu_peak of the surface times the axle load
    "peak_rear": "N",
    "torque": "N m",          # brake torque per front wheel
    "pitch": "rad",
    "heave": "m",
    "y_U": "m/s",             # measurements
    "y_omega_front": "rad/s",
    "y_omega_rear": "rad/s",
    "surface_B": "-",         # Magic Formula coefficients under the front axle
    "surface_C": "-",
    "surface_D": "-",
    "surface_E": "-",
}


@dataclass
class SimulationResult:
    """One braking run.

    Attributes
    ----------
    time : ndarray
        Sample times [s], one per control period.
    signals : dict of str to ndarray
        Named time series (units in :data:`SIGNAL_UNITS`); controller
        diagnostics are added as ``ctrl_<field>``.
    metrics : RunMetrics
        Stop time and distance, slips, lock time, utilisation, ratio to bound.
    bound : BrakingBound
        The analytic bound of this stop.
    settings : dict
        Controller, surface, initial speed, seed and the loop's constants.
    step_us : ndarray
        Wall time of each controller step [microseconds].
    estimator : dict or None
        Estimation figures when an observer ran (see
        :func:`~dcee_abs.metrics.estimator_metrics`).
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    metrics: RunMetrics
    bound: BrakingBound
    settings: dict = field(default_factory=dict)
    step_us: np.ndarray = field(default_factory=lambda: np.zeros(0))
    estimator: dict | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def to_pandas(self):
        """The time series as a :class:`pandas.DataFrame` indexed by time [s].

        Needs pandas (``pip install 'dcee-abs[data]'``).
        """
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - depends on the environment
            raise ImportError("to_pandas() needs pandas: pip install 'dcee-abs[data]'") from None
        frame = pd.DataFrame({k: v for k, v in self.signals.items() if k != "time"},
                             index=pd.Index(self.time, name="time"))
        frame.attrs["units"] = dict(SIGNAL_UNITS)
        frame.attrs["settings"] = dict(self.settings)
        return frame

    def plot(self, axes=None):
        """Speeds, slips, forces and torque against time; returns the axes."""
        from .plots import plot_run
        return plot_run(self, axes=axes)

    def summary(self) -> dict:
        """Settings and metrics as one flat, JSON-ready dictionary."""
        out = {**self.settings, **self.metrics.as_dict()}
        if self.estimator is not None:
            out["estimator"] = dict(self.estimator)
        return out


def simulate(controller: Controller, road="dry", v0: float = 20.0, *,
             vehicle: VehicleParams | None = None, sensors: SpeedSensors | None = None,
             seed: int | np.random.SeedSequence = 0, dt: float = DT, substep: float = 1e-4,
             v_stop: float = V_STOP, t_max: float | None = None,
             observer=None,
             progress: Callable[[float, float], None] | None = None) -> SimulationResult:
    """Run one straight-line stop in closed loop.

    Parameters
    ----------
    controller : Controller
        Brake controller (see :mod:`dcee_abs.control.base`).
    road : Road, Surface or str
        The road: a schedule, a surface, a preset name or ``"B,C,D,E"``.
    v0 : float
        Initial speed [m/s]; the car starts free rolling at static equilibrium.
    vehicle : VehicleParams, optional
        The car (default: Table 1, Jaguar XJ); also the controller's model.
    sensors : SpeedSensors, optional
        Measurement noise (default: the paper's).
    seed : int or numpy.random.SeedSequence
        Seeds every random draw of the run.
    dt : float
        Control period [s] (default 1 ms).
    substep : float
        Largest plant RK4 step [s] (default 0.1 ms).
    v_stop : float
        Speed that ends the run [m/s] (default 0.5 m/s).
    t_max : float, optional
        Longest run [s]; default three times the bound's stop time plus 2 s.
    observer : estimator, optional
        A state and tyre estimator (such as
        :class:`~dcee_abs.estimation.RegularizedParticleFilter`) run beside the
        controller on the same measurements; its posterior mean, spread and
        diagnostics are logged as ``est_*`` signals and summarised in
        ``result.estimator``.  A controller with its own estimator (DCEE)
        exposes it as ``inner_estimator`` and is logged the same way (its
        estimator step time is then the controller's).
    progress : callable, optional
        Called as ``progress(t, U)`` every 100 periods with the time [s] and the
        body speed [m/s].

    Returns
    -------
    SimulationResult
    """
    if not (isinstance(v0, (int, float)) and math.isfinite(v0) and v0 > 0):
        raise InputError(f"initial speed {v0!r} m/s must be a finite number > 0")
    if not v_stop >= 0:
        raise InputError(f"stop speed {v_stop!r} m/s must be >= 0")
    if not (dt > 0 and math.isfinite(dt)):
        raise InputError(f"control period {dt!r} s must be > 0")
    vehicle = vehicle or VehicleParams()
    sensors = sensors or SpeedSensors()
    road = as_road(road)
    bound = stopping_bound(road, v0, v_stop, vehicle)
    if t_max is None:
        t_max = 3.0 * bound.time + 2.0
    plant = SevenDofPlant(vehicle, road, substep=substep)

    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng_sensors, rng_estimator, rng_controller = (np.random.default_rng(s) for s in seq.spawn(3))
    u_max = vehicle.brake_torque_max
    controller.reset(ControlContext(vehicle=vehicle, dt=dt, u_max=u_max, rng=rng_controller))

    n_max = int(math.ceil(t_max / dt)) + 2
    log = {name: np.empty(n_max) for name in SIGNAL_UNITS}
    diag_fields = tuple(getattr(controller, "diagnostic_fields", ()))
    diag_log = {f"ctrl_{f}": np.empty(n_max) for f in diag_fields}
    step_us = np.empty(n_max)
    inner = getattr(controller, "inner_estimator", None)
    if observer is not None and inner is not None:
        raise InputError(f"controller {controller.name!r} estimates on its own: "
                         "run it without an observer")
    watched = observer if observer is not None else inner
    est_log = _estimator_log(watched, n_max) if watched is not None else {}
    est_us = np.empty(n_max)

    s = plant.initial_state(v0)
    u_prev = 0.0
    stop_time = stop_distance = None
    needs_truth = bool(getattr(controller, "needs_truth", False))
    k = 0
    while True:
        t = k * dt
        out = plant.evaluate(t, s, u_prev)
        y = sensors.measure(s, rng_sensors)
        front_surface = road.surfaces_at(t, *plant.road_positions(s))[0]
        truth = _truth_snapshot(s, out, front_surface) if needs_truth else None
        if observer is not None:
            t0 = time.perf_counter_ns()
            post = observer.reset(y, rng_estimator) if k == 0 else observer.step(y, u_prev)
            est_us[k] = (time.perf_counter_ns() - t0) * 1e-3
            _record_estimate(est_log, k, post, observer.diagnostics)
        meas = Measurement(k=k, t=t, y=y, u_prev=u_prev, truth=truth)
        t0 = time.perf_counter_ns()
        u = controller.step(meas)
        step_us[k] = (time.perf_counter_ns() - t0) * 1e-3
        if inner is not None:
            est_us[k] = step_us[k]
            _record_estimate(est_log, k, inner.posterior(), inner.diagnostics)
        u = float(u)
        if not math.isfinite(u):
            raise RuntimeError(f"controller {getattr(controller, 'name', controller)!r} "
                               f"returned torque {u!r} at t={t:.3f} s")
        u = min(max(u, 0.0), u_max)

        _record(log, k, t, s, out, u, y, front_surface)
        diag = controller.diagnostics if diag_fields else {}
        for f in diag_fields:
            diag_log[f"ctrl_{f}"][k] = diag[f]

        s_next = plant.step(t, s, u, dt)
        if not np.all(np.isfinite(s_next)):
            raise RuntimeError(f"plant state became non-finite at t={t:.4f} s")
        U_now, U_next = s[StateIndex.U], s_next[StateIndex.U]
        k += 1
        if U_next <= v_stop:
            frac = (U_now - v_stop) / (U_now - U_next) if U_now > U_next else 1.0
            stop_time = t + frac * dt
            stop_distance = float(s[StateIndex.X] + frac * (s_next[StateIndex.X] - s[StateIndex.X]))
            s = s_next
            break
        s = s_next
        if progress is not None and k % 100 == 0:
            progress(k * dt, float(s[StateIndex.U]))
        if k * dt >= t_max or k >= n_max - 1:
            break
        u_prev = u

    signals = {name: arr[:k].copy() for name, arr in log.items()}
    signals.update({name: arr[:k].copy() for name, arr in diag_log.items()})
    signals.update({name: arr[:k].copy() for name, arr in est_log.items()})
    step_us = step_us[:k].copy()
    metrics = compute_metrics(signals, dt, v0, v_stop, stop_time, stop_distance, bound, step_us)
    estimator = estimator_metrics(signals, est_us[:k]) if watched is not None else None
    settings = {
        "controller": getattr(controller, "name", type(controller).__name__),
        "surface": getattr(road, "name", str(road)),
        "v0_mps": float(v0),
        "v_stop_mps": float(v_stop),
        "seed": int(seq.entropy) if isinstance(seq.entropy, int) else str(seq.entropy),
        "dt_s": dt,
        "substep_s": plant.substep,
        "t_max_s": t_max,
        "R_m": vehicle.R,
    }
    if watched is not None:
        settings["observer"] = getattr(watched, "name", type(watched).__name__)
        settings["particles"] = getattr(watched, "n", None)
    return SimulationResult(time=signals["time"], signals=signals, metrics=metrics, bound=bound,
                            settings=settings, step_us=step_us, estimator=estimator)


def _truth_snapshot(s, out, front_surface) -> TruthSnapshot:
    """The true front-axle state, for the oracle."""
    ds = out.dstate
    # dV/dt at the front patch, from the body accelerations (small terms kept).
    cp, sp = math.cos(s[StateIndex.PHI]), math.sin(s[StateIndex.PHI])
    dV = (ds[StateIndex.U] * cp + ds[StateIndex.W] * sp
          - s[StateIndex.Q] * (s[StateIndex.U] * sp - s[StateIndex.W] * cp))
    return TruthSnapshot(U=float(s[StateIndex.U]), V_front=float(out.V[0]), dV_front=float(dV),
                         omega_front=float(s[StateIndex.OMEGA_1]), kappa_front=float(out.kappa[0]),
                         Fz_front=float(out.Fz[0]), Fx_front=float(out.Fx[0]),
                         surface_front=front_surface)


def _estimator_log(observer, n_max):
    from .estimation.particles import FIELDS
    names = [f"est_{f}" for f in FIELDS] + [f"est_std_{f}" for f in FIELDS]
    names += [f"est_min_{f}" for f in FIELDS] + [f"est_max_{f}" for f in FIELDS]
    names += [f"est_diag_{f}" for f in getattr(observer, "diagnostic_fields", ())]
    return {name: np.empty(n_max) for name in names}


def _record_estimate(est_log, k, post, diag):
    from .estimation.particles import FIELDS
    for i, f in enumerate(FIELDS):
        est_log[f"est_{f}"][k] = post.mean[i]
        est_log[f"est_std_{f}"][k] = post.std[i]
        est_log[f"est_min_{f}"][k] = post.minimum[i]
        est_log[f"est_max_{f}"][k] = post.maximum[i]
    for name, value in diag.items():
        est_log[f"est_diag_{name}"][k] = value


def _record(log, k, t, s, out, u, y, surface):
    log["time"][k] = t
    log["x"][k] = s[StateIndex.X]
    log["U"][k] = s[StateIndex.U]
    log["V_front"][k] = out.V[0]
    log["omega_front"][k] = 0.5 * (s[StateIndex.OMEGA_1] + s[StateIndex.OMEGA_2])
    log["omega_rear"][k] = 0.5 * (s[StateIndex.OMEGA_3] + s[StateIndex.OMEGA_4])
    log["kappa_front"][k] = out.kappa[0]
    log["kappa_rear"][k] = out.kappa[2]
    log["Fz_front"][k] = out.Fz[0] + out.Fz[1]
    log["Fz_rear"][k] = out.Fz[2] + out.Fz[3]
    log["Fx_front"][k] = out.Fx[0] + out.Fx[1]
    log["Fx_rear"][k] = out.Fx[2] + out.Fx[3]
    log["peak_front"][k] = out.mu_peak[0] * (out.Fz[0] + out.Fz[1])
    log["peak_rear"][k] = out.mu_peak[2] * (out.Fz[2] + out.Fz[3])
    log["torque"][k] = u
    log["pitch"][k] = s[StateIndex.PHI]
    log["heave"][k] = s[StateIndex.Z]
    log["y_U"][k] = y[0]
    log["y_omega_front"][k] = y[1]
    log["y_omega_rear"][k] = y[2]
    log["surface_B"][k] = surface.B
    log["surface_C"][k] = surface.C
    log["surface_D"][k] = surface.D
    log["surface_E"][k] = surface.E
