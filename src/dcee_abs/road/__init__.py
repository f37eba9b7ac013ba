"""Road and tyre: the Magic Formula, surfaces, road schedules and the road grammar."""

from .grammar import parse_road, parse_surface
from .schedule import ChangingRoad, DistanceSwitchRoad, Road, TimeSwitchRoad, UniformRoad, as_road
from .surfaces import DISTRIBUTIONS, DRY, ICE, PRESETS, SNOW, WET, WORLD, Surface, SurfaceDistribution
from .tir import TirSurface, TirTyre, read_tir
from .tyre import U_FLOOR, braking_slip, magic_formula, magic_formula_slope, slip_ratio

__all__ = [
    "DRY", "WET", "SNOW", "PRESETS", "Surface", "parse_surface", "parse_road",
    "Road", "ChangingRoad", "UniformRoad", "TimeSwitchRoad", "DistanceSwitchRoad", "as_road",
    "magic_formula", "magic_formula_slope", "slip_ratio", "braking_slip", "U_FLOOR",
    "TirTyre", "TirSurface", "read_tir", "SurfaceDistribution", "WORLD", "ICE", "DISTRIBUTIONS",
]
