"""Road and tyre: the Magic Formula, surfaces and road schedules."""

from .schedule import DistanceSwitchRoad, Road, TimeSwitchRoad, UniformRoad, as_road
from .surfaces import DRY, PRESETS, SNOW, WET, Surface, parse_surface
from .tyre import U_FLOOR, braking_slip, magic_formula, magic_formula_slope, slip_ratio

__all__ = [
    "DRY", "WET", "SNOW", "PRESETS", "Surface", "parse_surface",
    "Road", "UniformRoad", "TimeSwitchRoad", "DistanceSwitchRoad", "as_road",
    "magic_formula", "magic_formula_slope", "slip_ratio", "braking_slip", "U_FLOOR",
]
