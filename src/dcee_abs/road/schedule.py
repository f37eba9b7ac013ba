"""Road schedules: which surface each axle is on, in time or in distance.

A road has one verb, :meth:`surfaces_at`, that returns the surface under the
front and the rear axle.  The three roads here also describe themselves as
numbers (``table()``) so that the compiled plant can look the surface up at
every integration stage without calling back into Python; a road of your own
needs only :meth:`surfaces_at`.  Road coordinates are metres travelled from the front
axle's starting point, so at the start the front axle is at 0 and the rear at
``-L``; with a change in distance the front axle meets the new surface first and
the rear one a wheelbase later.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..errors import InputError
from .surfaces import Surface


class Road(Protocol):
    """Anything that says which surface each axle is on."""

    def surfaces_at(self, t: float, x_front: float, x_rear: float) -> tuple[Surface, Surface]:
        """Surfaces under the front and rear axle at time ``t`` [s] and road
        positions ``x_front``, ``x_rear`` [m]."""
        ...

    def surface_sequence(self) -> tuple[Surface, ...]:
        """Every surface the road holds, in order."""
        ...


def _coefficients(surface: Surface) -> np.ndarray:
    return np.array(surface.coefficients, dtype=float)


#: Kinds of :meth:`table`: one surface, a switch in time, a switch in road position.
UNIFORM, TIME_SWITCH, DISTANCE_SWITCH = 0, 1, 2


@dataclass(frozen=True)
class UniformRoad:
    """One surface everywhere, all the time.

    Parameters
    ----------
    surface : Surface
    """

    surface: Surface

    def surfaces_at(self, t, x_front, x_rear):
        return self.surface, self.surface

    def surface_sequence(self):
        return (self.surface,)

    def table(self):
        """The road as numbers for the compiled plant: ``(kind, threshold, before, after)``
        (``B, C, D, E`` arrays).  A road without ``table`` is read through
        :meth:`surfaces_at` at every integration stage instead."""
        c = _coefficients(self.surface)
        return UNIFORM, 0.0, c, c

    @property
    def name(self) -> str:
        return self.surface.name


@dataclass(frozen=True)
class TimeSwitchRoad:
    """Surface ``before`` until time ``t_switch`` [s], then ``after``, under both axles.

    This is the paper's changing road (dry to wet at 0.5 s).
    """

    before: Surface
    after: Surface
    t_switch: float

    def __post_init__(self):
        if not self.t_switch >= 0:
            raise InputError(f"switch time {self.t_switch!r} s must be >= 0")

    def surfaces_at(self, t, x_front, x_rear):
        s = self.after if t >= self.t_switch else self.before
        return s, s

    def surface_sequence(self):
        return (self.before, self.after)

    def table(self):
        """See :meth:`UniformRoad.table`; the threshold is the switch time [s]."""
        return (TIME_SWITCH, float(self.t_switch), _coefficients(self.before),
                _coefficients(self.after))

    @property
    def name(self) -> str:
        return f"{self.before.name}->{self.after.name}@{self.t_switch:g}s"


@dataclass(frozen=True)
class DistanceSwitchRoad:
    """Surface ``before`` up to road position ``x_switch`` [m], ``after`` beyond it.

    ``x_switch`` is measured from the front axle's starting point: the front axle
    meets the new surface after travelling ``x_switch``, the rear axle one
    wheelbase later.
    """

    before: Surface
    after: Surface
    x_switch: float

    def __post_init__(self):
        if not self.x_switch >= 0:
            raise InputError(f"switch distance {self.x_switch!r} m must be >= 0")

    def surfaces_at(self, t, x_front, x_rear):
        front = self.after if x_front >= self.x_switch else self.before
        rear = self.after if x_rear >= self.x_switch else self.before
        return front, rear

    def surface_sequence(self):
        return (self.before, self.after)

    def table(self):
        """See :meth:`UniformRoad.table`; the threshold is the road position [m]."""
        return (DISTANCE_SWITCH, float(self.x_switch), _coefficients(self.before),
                _coefficients(self.after))

    @property
    def name(self) -> str:
        return f"{self.before.name}->{self.after.name}@{self.x_switch:g}m"


def as_road(road) -> Road:
    """A :class:`Road` from a road, a :class:`Surface` or a surface string."""
    if isinstance(road, str):
        from .surfaces import parse_surface
        return UniformRoad(parse_surface(road))
    if isinstance(road, Surface):
        return UniformRoad(road)
    if hasattr(road, "surfaces_at"):
        return road
    raise InputError(f"not a road or surface: {road!r}")

