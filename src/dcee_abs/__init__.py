"""dcee-abs: anti-lock braking with Dual Control for Exploration and Exploitation.

The library's parts, one module per role:

* :mod:`dcee_abs.paper`: the paper's numbers (Tables 1-2, prior, noise, results);
* :mod:`dcee_abs.road`: Magic Formula tyre, surfaces, road schedules, the road grammar;
* :mod:`dcee_abs.vehicle`: vehicle parameters and the 7-DOF plant;
* :mod:`dcee_abs.sensors`: noisy speed sensors;
* :mod:`dcee_abs.env`: the braking environment (plant, road, sensors; ``reset``/``step``);
* :mod:`dcee_abs.estimation`: the regularised particle filter;
* :mod:`dcee_abs.control`: the controller interface and the controllers;
* :mod:`dcee_abs.simulation`: the closed loop, :func:`simulate` (recording in
  :mod:`dcee_abs.recording`);
* :mod:`dcee_abs.metrics`: run metrics and the physical bound.

Compiled code lives only in the ``_kernels.py`` modules; everything else is
the Python API.
"""

from .control import CONTROLLERS, Controller, make_controller
from .env import BrakingEnv
from .errors import InputError
from .metrics import BrakingBound, RunMetrics, brake_bound, decel_bound, stopping_bound
from .road import (DRY, SNOW, WET, ChangingRoad, DistanceSwitchRoad, Surface, TimeSwitchRoad,
                   UniformRoad, magic_formula, parse_road, parse_surface, slip_ratio)
from .sensors import SpeedSensors
from .simulation import SimulationResult, simulate
from .vehicle import SevenDofPlant, VehicleParams, jaguar_xj

__version__ = "0.9.29"

__all__ = [
    "simulate", "SimulationResult", "BrakingEnv", "Controller", "CONTROLLERS", "make_controller",
    "Surface", "DRY", "WET", "SNOW", "parse_surface", "parse_road", "UniformRoad",
    "TimeSwitchRoad", "DistanceSwitchRoad", "ChangingRoad", "magic_formula", "slip_ratio", "VehicleParams", "jaguar_xj",
    "SevenDofPlant", "SpeedSensors", "BrakingBound", "RunMetrics", "decel_bound",
    "stopping_bound", "brake_bound", "InputError", "__version__",
]
