"""The braking environment: plant, road and sensors, one control period per step.

:class:`BrakingEnv` is the world a brake controller lives in.  It holds the
7-DOF plant, the road, the brake actuator and the sensors, and steps
them one control period ``dt`` at a time with the stepwise interface of
Gymnasium::

    y, info = env.reset(seed=0)
    while True:
        y, reward, terminated, truncated, info = env.step(torque)
        if terminated or truncated:
            break

Each step holds the brake torque ``u`` [N m per front wheel, clipped to
``[0, u_max]``] over ``[t_k, t_k + dt]``, integrates the plant and measures the
new state.  The episode is ``terminated`` when the body speed falls to
``v_stop`` (the crossing is interpolated within the period: ``info`` then holds
``stop_time_s`` and ``stop_distance_m``) and ``truncated`` at ``t_max``.

Reward (for learning agents; the research metrics are in
:mod:`dcee_abs.metrics`): per step, the friction utilisation of the front
tyres minus one, ``|F_x,front| / (mu_peak F_z,front) - 1`` (0 at the peak of
the friction curve, -1 with no braking), and a further ``-1`` while a front
wheel is locked (``|kappa_front| > 0.5`` above 2 m/s).  Its sum over an episode
is minus the number of periods weighted by how far from the peak they were:
shorter stops at the peak score best.

Seeds: :meth:`BrakingEnv.reset` takes an integer or a
:class:`numpy.random.SeedSequence` and spawns it into three independent
streams, in this order: the sensors' (used here), the estimator's and the
controller's (offered in :attr:`BrakingEnv.streams` for whoever runs them).
Given a :class:`numpy.random.Generator` instead, the sensors draw from it
alone (this is how the Gymnasium wrapper hands in ``self.np_random``).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from .control.base import TruthSnapshot
from .errors import InputError
from .metrics import LOCK_MIN_SPEED, LOCK_SLIP, BrakingBound, check_brakes, stopping_bound
from .road.schedule import as_road
from .sensors import SpeedSensors
from .vehicle.actuator import parse_actuator
from .vehicle.params import VehicleParams
from .vehicle.plant import PlantOutputs, SevenDofPlant, StateIndex

#: Speed at which a run counts as stopped [m/s].
V_STOP = 0.5
#: Control period [s].
DT = 1e-3
#: Reward lost per period with a front wheel locked (see the module doc).
LOCK_PENALTY = 1.0
#: Longest run [control periods]: 2000 s at 1 ms, about 1 GB of recorded series.
MAX_STEPS = 2_000_000
#: Highest initial speed [m/s]: 720 km/h, beyond any road car (and the bound's
#: arithmetic stays finite).
MAX_SPEED = 200.0


def as_measurement(y) -> np.ndarray:
    """A sensor's reading as a float array ``[U, omega_f, omega_r]``; ``None``, for the
    whole reading or any part of it, is a missing sample (NaN)."""
    if y is None:
        return np.full(3, np.nan)
    try:
        out = np.array([np.nan if v is None else v for v in y], dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"sensors returned {y!r}: not three numbers [U, omega_f, omega_r]") from None
    if out.shape != (3,):
        raise ValueError(f"sensors returned {y!r}: not three numbers [U, omega_f, omega_r]")
    return out


def torque_pair(torque) -> tuple[float, float]:
    """``(front, rear)`` [N m] from one torque (the front wheels only) or a pair of
    them; ``ValueError`` naming the value for anything else (see :func:`torque_value`)."""
    if np.ndim(torque) == 1 and not isinstance(torque, (str, bytes)):
        try:
            items = list(torque)
        except TypeError:
            items = []
        if len(items) != 2:
            raise ValueError(f"brake torque {torque!r} is not a finite real number (front "
                             "wheels) or a pair of them (front, rear) [N m]")
        return torque_value(items[0]), torque_value(items[1])
    return torque_value(torque), 0.0


def torque_value(torque) -> float:
    """``torque`` as a float [N m], if it is one finite real number.

    A Python or numpy real scalar, or a 0-d array of one; not a bool, a string,
    a complex number, ``None`` or an array of several values.  Raises
    ``ValueError`` naming the value otherwise (the one check of the
    environment's ``step`` and of :func:`~dcee_abs.simulation.simulate`).
    """
    if (isinstance(torque, (bool, np.bool_, str, bytes)) or np.ndim(torque) != 0
            or np.iscomplexobj(torque)):
        raise ValueError(f"brake torque {torque!r} is not a finite real number [N m]")
    try:
        u = float(torque)
    except (TypeError, ValueError):
        raise ValueError(f"brake torque {torque!r} is not a finite real number [N m]") from None
    if not math.isfinite(u):
        raise ValueError(f"brake torque {torque!r} is not a finite real number [N m]")
    return u


@dataclass(frozen=True)
class Streams:
    """The independent random streams of one run, spawned from its seed.

    Attributes
    ----------
    sensors, estimator, controller : numpy.random.Generator or None
        ``None`` for the estimator and controller when the environment was
        reset with a generator rather than a seed.
    """

    sensors: np.random.Generator
    estimator: np.random.Generator | None
    controller: np.random.Generator | None


def seed_sequence(seed) -> np.random.SeedSequence:
    """A :class:`numpy.random.SeedSequence` from an integer ``>= 0``, a sequence or None.

    Raises
    ------
    InputError
        For a negative, fractional or non-numeric seed.
    """
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if seed is None:
        return np.random.SeedSequence()
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed {seed!r} must be an integer >= 0")
    return np.random.SeedSequence(int(seed))


def _checked_surfaces(road, t, x_front, x_rear):
    """``road.surfaces_at(...)``, or an error naming the road if it is not two surfaces."""
    pair = road.surfaces_at(t, x_front, x_rear)
    if not (isinstance(pair, tuple) and len(pair) == 2
            and all(hasattr(x, "tyre_row") for x in pair)):
        raise InputError(f"road {getattr(road, 'name', road)!r}: surfaces_at returned "
                         f"{pair!r}, not the (front, rear) surfaces")
    return pair


class BrakingEnv:
    """One straight-line stop of the 7-DOF car, stepped one control period at a time.

    Parameters
    ----------
    road : Road, Surface or str
        The road: a schedule, a surface, or its text (``"dry"``,
        ``"dry->wet@0.5s"``, ...; see :func:`~dcee_abs.road.parse_road`).
    v0 : float
        Initial speed [m/s]; the car starts free rolling at static equilibrium.
    vehicle : VehicleParams, optional
        The car (default: the paper's Table 1).
    sensors : SpeedSensors, optional
        The sensors (default: the paper's Gaussian noise).
    dt : float
        Control period [s] (default 1 ms).
    substep : float
        Largest plant RK4 step [s] (default 0.1 ms).
    v_stop : float
        Speed that ends the episode [m/s] (default 0.5 m/s); below ``v0``.
    t_max : float, optional
        Longest episode [s]; default three times the bound's stop time plus 2 s.
    actuator : IdealBrake, HydraulicBrake or str, optional
        Between the commanded torque and the wheel
        (:mod:`~dcee_abs.vehicle.actuator`; default the paper's ideal brake;
        text such as ``"hydraulic:tau=0.01"`` is parsed).  With all brakes each
        axle has its own, alike.
    brakes : {"front", "all"}
        The braked wheels: the paper's front axle (default), or all four (SPEC
        13); ``step`` then takes ``(front, rear)`` torques, and the bound is the
        four-wheel one.

    Attributes
    ----------
    bound : BrakingBound
        The analytic bound of this stop (:func:`~dcee_abs.metrics.stopping_bound`).
    u_max : float
        Largest brake torque per front wheel [N m].
    k, t : int, float
        Periods taken and the time [s] of the current sample.
    state : ndarray (11,)
        The plant state at ``t`` (see :class:`~dcee_abs.vehicle.plant.StateIndex`).
    outputs : PlantOutputs
        Forces, slips and loads at ``t``.
    front_surface : Surface
        The surface under the front axle at ``t``.
    measurement : ndarray (3,)
        The last measurement ``[U, omega_f, omega_r]``.
    streams : Streams
        The run's random streams (see the module doc).
    """

    def __init__(self, road="dry", v0: float = 20.0, *, vehicle: VehicleParams | None = None,
                 sensors: SpeedSensors | None = None, dt: float = DT, substep: float = 1e-4,
                 v_stop: float = V_STOP, t_max: float | None = None, actuator=None,
                 brakes: str = "front") -> None:
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise InputError(f"control period {dt!r} s must be a finite number > 0")
        if not (isinstance(v_stop, (int, float)) and math.isfinite(v_stop) and v_stop >= 0):
            raise InputError(f"stop speed {v_stop!r} m/s must be a finite number >= 0")
        if t_max is not None and not (isinstance(t_max, (int, float)) and math.isfinite(t_max)
                                      and t_max > 0):
            raise InputError(f"t_max {t_max!r} s must be a finite number > 0")
        self.vehicle = vehicle or VehicleParams()
        self.sensors = sensors or SpeedSensors()
        self.actuator = parse_actuator(actuator if actuator is not None else "ideal")
        self.brakes = check_brakes(brakes)
        #: The rear axle's brake (alike; unused with front-only braking).
        self.rear_actuator = copy.deepcopy(self.actuator)
        self.dt = float(dt)
        self.substep = substep
        self.v_stop = float(v_stop)
        self._t_max_given = t_max
        self.u_max = self.vehicle.brake_torque_max
        self._configure(as_road(road), v0)
        self.streams: Streams | None = None

    def _configure(self, road, v0) -> None:
        if not (isinstance(v0, (int, float)) and math.isfinite(v0) and v0 > 0):
            raise InputError(f"initial speed {v0!r} m/s must be a finite number > 0")
        if v0 > MAX_SPEED:
            raise InputError(f"initial speed {v0!r} m/s is above {MAX_SPEED:g} m/s "
                             f"({MAX_SPEED * 3.6:g} km/h), beyond any road car")
        if not v0 > self.v_stop:
            raise InputError(f"initial speed {v0!r} m/s must be above the stop speed "
                             f"{self.v_stop!r} m/s")
        _checked_surfaces(road, 0.0, 0.0, -self.vehicle.L)
        self.road = road
        self.v0 = float(v0)
        self.bound: BrakingBound = stopping_bound(road, self.v0, self.v_stop, self.vehicle,
                                                  self.brakes)
        t_max = self._t_max_given
        self.t_max = 3.0 * self.bound.time + 2.0 if t_max is None else float(t_max)
        steps = math.ceil(self.t_max / self.dt) + 1
        if steps > MAX_STEPS:
            raise InputError(
                f"a stop from {self.v0:g} m/s on {getattr(road, 'name', road)} may take "
                f"{self.t_max:.3g} s (t_max; the ideal stop takes {self.bound.time:.3g} s): more "
                f"than {MAX_STEPS} control periods of {self.dt:g} s; lower the speed or t_max")
        self.max_steps = int(steps)
        self.plant = SevenDofPlant(self.vehicle, road, substep=self.substep)

    # ------------------------------------------------------------------ API
    def reset(self, seed=None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start a new stop; return the first measurement and an info record.

        Parameters
        ----------
        seed : int, numpy.random.SeedSequence, numpy.random.Generator or None
            Seeds the run (module doc).  None: a fresh seed on the first reset,
            the same streams continued afterwards.
        options : dict, optional
            ``{"v0": speed [m/s], "road": road}`` to change the stop.

        Returns
        -------
        measurement : ndarray (3,)
            ``[U, omega_f, omega_r]`` at ``t = 0`` [m/s, rad/s, rad/s].
        info : dict
            ``t`` [s], ``k``.
        """
        options = dict(options or {})
        unknown = set(options) - {"v0", "road"}
        if unknown:
            raise InputError(f"unknown reset option(s) {sorted(unknown)}: use v0, road")
        if options:
            self._configure(as_road(options.get("road", self.road)), options.get("v0", self.v0))
        if isinstance(seed, np.random.Generator):
            self.streams = Streams(seed, None, None)
            self.seed_sequence = None
        elif seed is not None or self.streams is None:
            self.seed_sequence = seed_sequence(seed)
            self.streams = Streams(*(np.random.default_rng(s)
                                     for s in self.seed_sequence.spawn(3)))
        self.k = 0
        self.t = 0.0
        self.state = self.plant.initial_state(self.v0)
        self.actuator.reset(self.dt, self.u_max)
        self.rear_actuator.reset(self.dt, self.u_max)
        if callable(getattr(self.sensors, "reset", None)):
            self.sensors.reset(self.dt)                  # sensors with a clock (faults)
        self.u_prev = self.u_prev_rear = 0.0
        self.stop_time = self.stop_distance = None
        self._sample()
        return self.measurement, {"t": 0.0, "k": 0}

    def step(self, torque: float) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Command ``torque`` [N m per front wheel] for one period (the actuator
        turns it into the torque the wheel gets, :attr:`u_prev`); measure the new state.

        With ``brakes="all"``, ``torque`` may be ``(front, rear)`` [N m per wheel of
        each axle] (the rear's applied torque is :attr:`u_prev_rear`); one number
        brakes the front wheels only.  A rear torque on a front-only car is an error.

        Returns
        -------
        measurement : ndarray (3,)
        reward : float
            See the module doc.
        terminated : bool
            The car has stopped (``info`` holds ``stop_time_s``, ``stop_distance_m``).
        truncated : bool
            ``t_max`` reached before the stop.
        info : dict
            ``t`` [s], ``k``, and at the stop ``stop_time_s`` [s], ``stop_distance_m`` [m].
        """
        front, rear = torque_pair(torque)
        if rear != 0.0 and self.brakes == "front":
            raise ValueError(f"rear brake torque {rear!r} N m on a car that brakes the front "
                             "wheels only (brakes='front')")
        u = self.actuator.apply(min(max(front, 0.0), self.u_max))   # what the wheel gets
        u_rear = (self.rear_actuator.apply(min(max(rear, 0.0), self.u_max))
                  if self.brakes == "all" else 0.0)
        s, t, dt = self.state, self.t, self.dt
        s_next = self.plant.step(t, s, u, dt, u_rear)
        if not np.all(np.isfinite(s_next)):
            raise RuntimeError(f"plant state became non-finite at t={t:.4f} s")
        self.k += 1
        info = {"t": self.k * dt, "k": self.k}
        U_now, U_next = s[StateIndex.U], s_next[StateIndex.U]
        terminated = bool(U_next <= self.v_stop)
        if terminated:
            frac = (U_now - self.v_stop) / (U_now - U_next) if U_now > U_next else 1.0
            self.stop_time = t + frac * dt
            self.stop_distance = float(s[StateIndex.X]
                                       + frac * (s_next[StateIndex.X] - s[StateIndex.X]))
            info["stop_time_s"], info["stop_distance_m"] = self.stop_time, self.stop_distance
        truncated = not terminated and (self.k * dt >= self.t_max or self.k >= self.max_steps)
        self.state, self.t, self.u_prev, self.u_prev_rear = s_next, self.k * dt, u, u_rear
        self._sample()
        return self.measurement, self._reward(), terminated, truncated, info

    # -------------------------------------------------------------- helpers
    def _sample(self) -> None:
        """Outputs, front surface and measurement of the current state."""
        s = self.state
        pair = _checked_surfaces(self.road, self.t, *self.plant.road_positions(s))
        self.outputs: PlantOutputs = self.plant.evaluate(self.t, s, self.u_prev,
                                                         self.u_prev_rear)
        self.rear_surface = pair[1]
        self.front_surface = pair[0]
        self.measurement = as_measurement(self.sensors.measure(s, self.streams.sensors))

    def _reward(self) -> float:
        out = self.outputs
        peak = out.mu_peak[0] * (out.Fz[0] + out.Fz[1])
        force = abs(out.Fx[0] + out.Fx[1])
        reward = (force / peak if peak > 0 else 0.0) - 1.0
        if abs(out.kappa[0]) > LOCK_SLIP and self.state[StateIndex.U] > LOCK_MIN_SPEED:
            reward -= LOCK_PENALTY
        return float(reward)

    def truth(self) -> TruthSnapshot:
        """The true front-axle state at ``t``, for controllers allowed to see it (the oracle)."""
        s, out = self.state, self.outputs
        ds = out.dstate
        # dV/dt at the front patch, from the body accelerations (small terms kept).
        cp, sp = math.cos(s[StateIndex.PHI]), math.sin(s[StateIndex.PHI])
        dV = (ds[StateIndex.U] * cp + ds[StateIndex.W] * sp
              - s[StateIndex.Q] * (s[StateIndex.U] * sp - s[StateIndex.W] * cp))
        return TruthSnapshot(U=float(s[StateIndex.U]), V_front=float(out.V[0]),
                             dV_front=float(dV), omega_front=float(s[StateIndex.OMEGA_1]),
                             kappa_front=float(out.kappa[0]), Fz_front=float(out.Fz[0]),
                             Fx_front=float(out.Fx[0]), surface_front=self.front_surface,
                             V_rear=float(out.V[2]), omega_rear=float(s[StateIndex.OMEGA_3]),
                             kappa_rear=float(out.kappa[2]), Fz_rear=float(out.Fz[2]),
                             Fx_rear=float(out.Fx[2]), surface_rear=self.rear_surface)
