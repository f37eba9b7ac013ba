"""The controller role: ``reset(context)`` once, then ``step(measurement) -> torque``.

Every controller (DCEE, the extremum-seeking baselines, the oracle, a user's
own) implements :class:`Controller`.  Data flows one way: the simulation hands a
:class:`Measurement` in and takes a brake torque out.  What a controller wants
to show of its insides leaves through one record, :attr:`Controller.diagnostics`,
whose keys are fixed by :attr:`Controller.diagnostic_fields`; the simulation
stores it every step as time series.

Torque convention: the returned value is the brake torque magnitude ``u >= 0``
[N m] on **each front wheel**; the plant applies ``T_1 = T_2 = -u`` in eq. (6)
and no torque to the rear wheels.  The simulation clips it to
``[0, context.u_max]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Mapping, Protocol, runtime_checkable

import numpy as np

from ..paper import SENSOR_NOISE_VARIANCE
from ..road.surfaces import Surface
from ..vehicle.params import VehicleParams


@dataclass(frozen=True)
class ControlContext:
    """What a controller is told before a run.

    Attributes
    ----------
    vehicle : VehicleParams
        The controller's model of the car (by default the plant's own).
    dt : float
        Control period [s].
    u_max : float
        Largest brake torque per front wheel [N m].
    rng : numpy.random.Generator
        The controller's own random stream; it must draw from nothing else.
    actuator : str
        The brake between the command and the wheel, in the text form of
        :func:`~dcee_abs.vehicle.actuator.parse_actuator` (``"ideal"`` by
        default); a controller may model it or ignore it.
    wheel_sensor : str
        The kind of wheel-speed sensor, as :func:`~dcee_abs.sensors.make_sensors`
        takes it (``"gaussian"`` or ``"toothed:teeth=N"``): what the car's
        designer knows of it (never of its faults).
    noise_variance : tuple of 3 floats
        The sensors' nominal noise variances of ``[U, omega_f, omega_r]``
        [m^2/s^2, rad^2/s^2, rad^2/s^2] (their data sheet).
    body_speed : bool
        Whether the car has a body-speed sensor (production cars do not).
    brakes : {"front", "all"}
        Which wheels the car brakes: the paper's front axle (``step`` returns one
        torque, per front wheel), or all four (``step`` may return
        ``(front, rear)``, per wheel of each axle; one number brakes the front
        wheels only).
    """

    vehicle: VehicleParams
    dt: float
    u_max: float
    rng: np.random.Generator
    actuator: str = "ideal"
    wheel_sensor: str = "gaussian"
    noise_variance: tuple[float, float, float] = SENSOR_NOISE_VARIANCE
    body_speed: bool = True
    brakes: str = "front"


@dataclass(frozen=True)
class TruthSnapshot:
    """The true state of the front axle (and the rear), for controllers allowed to see it.

    Only controllers with ``needs_truth = True`` (the oracle) receive one; a fair
    controller sees only the noisy measurement.

    Attributes
    ----------
    U : float
        Body longitudinal speed [m/s].
    V_front : float
        Ground speed at the front contact patches [m/s].
    dV_front : float
        Its time derivative [m/s^2].
    omega_front : float
        Front wheel spin [rad/s].
    kappa_front : float
        Front slip ratio [-].
    Fz_front : float
        Normal load on one front tyre [N].
    Fx_front : float
        Longitudinal force of one front tyre [N] (negative braking).
    surface_front : Surface
        The surface under the front axle.
    V_rear, omega_rear, kappa_rear, Fz_rear, Fx_rear, surface_rear
        The same of the rear axle (None where not given).
    """

    U: float
    V_front: float
    dV_front: float
    omega_front: float
    kappa_front: float
    Fz_front: float
    Fx_front: float
    surface_front: Surface
    V_rear: float | None = None
    omega_rear: float | None = None
    kappa_rear: float | None = None
    Fz_rear: float | None = None
    Fx_rear: float | None = None
    surface_rear: Surface | None = None


@dataclass(frozen=True)
class Measurement:
    """What a controller receives each control period.

    Attributes
    ----------
    k : int
        Step index (0 at the start of braking).
    t : float
        Time [s].
    y : ndarray (3,)
        Noisy ``[U, omega_f, omega_r]`` [m/s, rad/s, rad/s].
    u_prev : float
        Torque applied over the last period [N m] (0 before the first step).
    truth : TruthSnapshot or None
        The true front-axle state, only for controllers with ``needs_truth``.
    u_prev_rear : float
        Torque applied to each rear wheel over the last period [N m] (0 with
        front-only braking).
    """

    k: int
    t: float
    y: np.ndarray
    u_prev: float
    truth: TruthSnapshot | None = None
    u_prev_rear: float = 0.0


@runtime_checkable
class Controller(Protocol):
    """A brake controller.

    Attributes
    ----------
    name : str
        Short name used on the command line and in tables.
    needs_truth : bool
        True only for the oracle; the simulation then fills ``Measurement.truth``.
    diagnostic_fields : tuple of str
        Keys of :attr:`diagnostics`, the same every step.
    diagnostics : Mapping[str, float]
        The controller's internal signals after the last ``step``.
    """

    name: ClassVar[str]
    needs_truth: ClassVar[bool]
    diagnostic_fields: ClassVar[tuple[str, ...]]

    @property
    def diagnostics(self) -> Mapping[str, float]: ...

    def reset(self, context: ControlContext) -> None:
        """Prepare for a new run."""
        ...

    def step(self, measurement: Measurement) -> float:
        """Brake torque per front wheel [N m] for the next control period."""
        ...
