"""dcee-abs: anti-lock braking with Dual Control for Exploration and Exploitation.

The library's parts, one module per role:

* :mod:`dcee_abs.road`: Magic Formula tyre, surfaces, road schedules;
* :mod:`dcee_abs.vehicle`: vehicle parameters and the 7-DOF plant;
* :mod:`dcee_abs.sensors`: noisy speed sensors;
* :mod:`dcee_abs.control`: the controller interface and the controllers;
* :mod:`dcee_abs.simulation`: the closed loop, :func:`simulate`;
* :mod:`dcee_abs.metrics`: run metrics and the physical bound.
"""

from .control import CONTROLLERS, Controller, make_controller
from .errors import InputError
from .metrics import BrakingBound, RunMetrics, decel_bound, stopping_bound
from .road import (DRY, SNOW, WET, DistanceSwitchRoad, Surface, TimeSwitchRoad, UniformRoad,
                   magic_formula, parse_surface, slip_ratio)
from .sensors import SpeedSensors
from .simulation import SimulationResult, simulate
from .vehicle import SevenDofPlant, VehicleParams, jaguar_xj

__version__ = "0.3.0"

__all__ = [
    "simulate", "SimulationResult", "Controller", "CONTROLLERS", "make_controller",
    "Surface", "DRY", "WET", "SNOW", "parse_surface", "UniformRoad", "TimeSwitchRoad",
    "DistanceSwitchRoad", "magic_formula", "slip_ratio", "VehicleParams", "jaguar_xj",
    "SevenDofPlant", "SpeedSensors", "BrakingBound", "RunMetrics", "decel_bound",
    "stopping_bound", "InputError", "__version__",
]
