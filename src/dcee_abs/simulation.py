"""The closed loop: sensors, controller, plant, every control period.

:func:`simulate` runs one straight-line stop over a
:class:`~dcee_abs.env.BrakingEnv` and returns a :class:`SimulationResult` with
named time series (:mod:`~dcee_abs.recording`), the SPEC 8 metrics
(:mod:`~dcee_abs.metrics`) and the analytic bound.  Each period ``k``
(``t_k = k dt``):

1. the environment has measured the plant state at ``t_k`` (its own random
   stream);
2. an observer, if any, takes the measurement; the controller turns it into a
   torque ``u_k``, clipped to ``[0, u_max]`` (its step is timed);
3. the sample is recorded and the environment integrates the plant over
   ``[t_k, t_k + dt]`` with ``u_k`` held.

The run ends when the body speed falls to ``v_stop`` (the crossing is
interpolated within the period) or at ``t_max``.

Seeds: one integer (or :class:`numpy.random.SeedSequence`) seeds the run; the
environment spawns it into independent children for the sensors, the estimator
and the controller, in that order, so one seed reproduces a run bit for bit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .control.base import ControlContext, Controller, Measurement
from .env import DT, V_STOP, BrakingEnv, torque_pair, torque_value
from .errors import InputError
from .paper import SENSOR_NOISE_VARIANCE
from .metrics import BrakingBound, RunMetrics, compute_metrics, estimator_metrics
from .recording import SIGNAL_UNITS, Recorder
from .sensors import SpeedSensors
from .vehicle.params import VehicleParams
from .vehicle.plant import StateIndex

__all__ = ["simulate", "SimulationResult", "SIGNAL_UNITS", "V_STOP", "DT"]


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


def simulate(controller: Controller | str, road="dry", v0: float = 20.0, *,
             vehicle: VehicleParams | None = None, sensors: SpeedSensors | None = None,
             seed: int | np.random.SeedSequence = 0, dt: float = DT, substep: float = 1e-4,
             v_stop: float = V_STOP, t_max: float | None = None,
             observer=None, actuator=None, brakes: str = "front",
             progress: Callable[[float, float], None] | None = None) -> SimulationResult:
    """Run one straight-line stop in closed loop.

    Parameters
    ----------
    controller : Controller or str
        Brake controller (see :mod:`dcee_abs.control.base`), or a registered name
        (``"dcee"``, ``"csp"``, ...: :func:`~dcee_abs.control.make_controller` with its
        defaults).
    road : Road, Surface or str
        The road: a schedule, a surface, or its text in the road grammar
        (``"dry"``, ``"B,C,D,E"``, ``"dry->wet@0.5s"``; :func:`~dcee_abs.road.parse_road`).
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
    actuator : IdealBrake, HydraulicBrake or str, optional
        The brake between the controller's command and the wheel (default
        ideal; see :mod:`~dcee_abs.vehicle.actuator`).  The controller is told
        nothing of it; the applied torque is recorded as ``brake_torque``.
    brakes : {"front", "all"}
        The braked wheels: the paper's front axle (default), or all four (SPEC
        13): the controller is told (``ControlContext.brakes``) and may return
        ``(front, rear)`` torques; the bound is then the four-wheel one, and a
        rear lock counts as a lock.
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
    if isinstance(controller, str):
        from .control import make_controller        # (the registry imports every controller)
        controller = make_controller(controller)
    elif not (callable(getattr(controller, "reset", None))
              and callable(getattr(controller, "step", None))):
        raise InputError(f"controller {controller!r} is neither a controller (reset, step) "
                         "nor a registered name")
    env = BrakingEnv(road, v0, vehicle=vehicle, sensors=sensors, dt=dt, substep=substep,
                     v_stop=v_stop, t_max=t_max, actuator=actuator, brakes=brakes)
    y, _ = env.reset(seed=seed)
    inner_sensors = getattr(env.sensors, "sensors", env.sensors)          # under any faults
    wheel_sensor, _, no_body = _sensor_text(inner_sensors).partition(" + ")
    controller.reset(ControlContext(vehicle=env.vehicle, dt=env.dt, u_max=env.u_max,
                                    rng=env.streams.controller,
                                    actuator=env.actuator.describe(),
                                    wheel_sensor=wheel_sensor, body_speed=not no_body,
                                    brakes=env.brakes,
                                    noise_variance=tuple(float(v) for v in getattr(
                                        inner_sensors, "variance", SENSOR_NOISE_VARIANCE))))
    inner = getattr(controller, "inner_estimator", None)
    if observer is not None and inner is not None:
        raise InputError(f"controller {_name(controller)!r} estimates on its own: "
                         "run it without an observer")
    watched = observer if observer is not None else inner
    diag_fields = tuple(getattr(controller, "diagnostic_fields", ()))
    recorder = Recorder(diag_fields,
                        getattr(watched, "diagnostic_fields", ()) if watched is not None else None,
                        capacity=env.max_steps + 1)
    needs_truth = bool(getattr(controller, "needs_truth", False))
    u_prev = u_prev_rear = 0.0
    while True:
        k, t = env.k, env.t
        if observer is not None:
            t0 = time.perf_counter_ns()
            post = observer.reset(y, env.streams.estimator) if k == 0 else observer.step(y, u_prev)
            recorder.estimate(k, post, observer.diagnostics, (time.perf_counter_ns() - t0) * 1e-3)
        meas = Measurement(k=k, t=t, y=y, u_prev=u_prev, truth=env.truth() if needs_truth else None,
                           u_prev_rear=u_prev_rear)
        t0 = time.perf_counter_ns()
        u = controller.step(meas)
        step_us = (time.perf_counter_ns() - t0) * 1e-3
        if inner is not None:
            recorder.estimate(k, inner.posterior(), inner.diagnostics, step_us)
        u, u_rear = _checked_torque(u, controller, t, env.u_max, env.brakes)
        recorder.sample(env, u, step_us, controller.diagnostics if diag_fields else None,
                        u_rear)
        y, _, terminated, truncated, _ = env.step((u, u_rear))
        recorder.applied(env.u_prev, env.u_prev_rear)
        if terminated or truncated:
            break
        if progress is not None and env.k % 100 == 0:
            progress(env.t, float(env.state[StateIndex.U]))
        u_prev, u_prev_rear = u, u_rear
    return _result(env, controller, recorder, watched)


def _name(controller) -> str:
    return getattr(controller, "name", type(controller).__name__)


def _checked_torque(u, controller, t: float, u_max: float,
                    brakes: str = "front") -> tuple[float, float]:
    """The controller's ``(front, rear)`` torques as floats in ``[0, u_max]``; an error
    naming the controller for anything that is not one finite real number (or, with
    all brakes, two), or for a rear torque on a front-only car."""
    try:
        front, rear = torque_value(u), 0.0
    except ValueError:
        if brakes == "front":
            raise RuntimeError(f"controller {_name(controller)!r} returned torque {u!r} at "
                               f"t={t:.3f} s: not one finite real number [N m] (a car "
                               "that brakes the front wheels only)") from None
        try:
            front, rear = torque_pair(u)
        except ValueError:
            raise RuntimeError(f"controller {_name(controller)!r} returned torque {u!r} at "
                               f"t={t:.3f} s: not one finite real number or a (front, rear) "
                               "pair of them [N m]") from None
    return min(max(front, 0.0), u_max), min(max(rear, 0.0), u_max)


def _sensor_text(sensors) -> str:
    """``gaussian`` or ``toothed:teeth=N``, ``+ no body speed``: the sensors of a run."""
    inner = getattr(sensors, "sensors", sensors)               # under any faults
    text = inner.describe() if callable(getattr(inner, "describe", None)) else (
        "gaussian" if isinstance(inner, SpeedSensors) else type(inner).__name__)
    body = getattr(inner, "body", inner)
    if not getattr(body, "body_speed", True):
        text += " + no body speed"
    return text


def _fault_record(signals, dt: float) -> dict:
    """What the fault handling declared: when first [s] (None: never), each signal's
    final status, the time braked on the fallback [s], the readings dropped."""
    from .control.fault_handling import STATUS
    names = {code: name for name, code in STATUS.items()}
    declared = signals["ctrl_fault_declared"]
    return {"declared_at_s": float(signals["time"][int(np.argmax(declared > 0))])
            if declared.max() > 0 else None,
            **{f"status_{sig}": names.get(float(signals[f"ctrl_fault_{sig}"][-1]), "?")
               for sig in ("U", "omega_f", "omega_r")},
            "fallback_s": float(signals["ctrl_fallback"].sum() * dt),
            "outliers": int(signals["ctrl_outliers"][-1])}


def _result(env: BrakingEnv, controller, recorder: Recorder, watched) -> SimulationResult:
    """Signals, metrics and settings of a finished run."""
    signals = recorder.signals()
    step_us = recorder.step_us
    metrics = compute_metrics(signals, env.dt, env.v0, env.v_stop, env.stop_time,
                              env.stop_distance, env.bound, step_us)
    estimator = (estimator_metrics(signals, recorder.estimator_step_us)
                 if watched is not None else None)
    seq = env.seed_sequence
    settings = {
        "controller": _name(controller),
        "surface": getattr(env.road, "name", str(env.road)),
        "v0_mps": env.v0,
        "v_stop_mps": env.v_stop,
        "seed": (None if seq is None else
                 int(seq.entropy) if isinstance(seq.entropy, int) else str(seq.entropy)),
        "dt_s": env.dt,
        "substep_s": env.plant.substep,
        "t_max_s": env.t_max,
        "R_m": env.vehicle.R,
        "actuator": env.actuator.describe(),
        "brakes": env.brakes,
    }
    settings["sensors"] = _sensor_text(env.sensors)
    if hasattr(env.sensors, "faults"):
        settings["faults"] = env.sensors.describe()
    if getattr(controller, "faults", None) is not None and "ctrl_fault_declared" in signals:
        settings["fault_handling"] = _fault_record(signals, env.dt)
    if watched is not None:
        settings["observer"] = getattr(watched, "name", type(watched).__name__)
        settings["particles"] = getattr(watched, "n", None)
    return SimulationResult(time=signals["time"], signals=signals, metrics=metrics,
                            bound=env.bound, settings=settings, step_us=step_us,
                            estimator=estimator)
