"""Road schedules: which surface each axle is on, in time or in distance.

A road has one verb, :meth:`Road.surfaces_at`, that returns the surface under
the front and the rear axle.  The roads here also describe themselves as
numbers (:meth:`ChangingRoad.table`) so that the compiled plant can look the
surface up at every integration stage without calling back into Python; a road
of your own needs only :meth:`~Road.surfaces_at`.

Road coordinates are metres travelled from the front axle's starting point, so
at the start the front axle is at 0 and the rear at ``-L``; with a change in
distance the front axle meets the new surface first and the rear one a
wheelbase later.  A change in time comes under both axles at once.

The text form of every road here (``dry``, ``B,C,D,E``, ``dry->wet@0.5s``,
``dry->wet@9m``, ``dry->wet@0.5s->snow@1.5s``) is read by
:func:`dcee_abs.road.grammar.parse_road`, and a road's :attr:`name` is that
text.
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


#: Kinds of :meth:`ChangingRoad.table`: changes in time [s] or in road position [m].
IN_TIME, IN_DISTANCE = 0, 1
#: Units of a change as the grammar writes them.
UNITS = {"s": IN_TIME, "m": IN_DISTANCE}


@dataclass(frozen=True)
class ChangingRoad:
    """Surfaces one after another, each change at a time or at a road position.

    Parameters
    ----------
    surfaces : tuple of Surface
        The surfaces in the order the car meets them (one or more).
    changes : tuple of float
        Where each next surface begins: one value fewer than ``surfaces``,
        increasing, each ``>= 0``; seconds from the start of braking
        (``unit="s"``) or metres of road from the front axle's start
        (``unit="m"``).
    unit : {"s", "m"}
        Whether the changes are in time (both axles at once) or in distance
        (each axle as it passes).
    """

    surfaces: tuple[Surface, ...]
    changes: tuple[float, ...] = ()
    unit: str = "s"

    def __post_init__(self):
        surfaces = tuple(self.surfaces)
        changes = tuple(float(c) for c in self.changes)
        if not surfaces or not all(hasattr(s, "tyre_row") for s in surfaces):
            raise InputError(f"a road needs one or more surfaces, got {self.surfaces!r}")
        if self.unit not in UNITS:
            raise InputError(f"change unit {self.unit!r} must be 's' (time) or 'm' (distance)")
        if len(changes) != len(surfaces) - 1:
            raise InputError(f"{len(surfaces)} surfaces need {len(surfaces) - 1} changes, "
                             f"got {len(changes)}")
        what = "switch time" if self.unit == "s" else "switch distance"
        for c in changes:
            if not (c >= 0 and np.isfinite(c)):
                raise InputError(f"{what} {c!r} {self.unit} must be a finite number >= 0")
        for a, b in zip(changes, changes[1:]):
            if not b > a:
                raise InputError(f"changes must come one after another: {b:g}{self.unit} "
                                 f"after {a:g}{self.unit}")
        object.__setattr__(self, "surfaces", surfaces)
        object.__setattr__(self, "changes", changes)

    def _index(self, q: float) -> int:
        i = 0
        for c in self.changes:
            if q >= c:
                i += 1
        return i

    def surfaces_at(self, t, x_front, x_rear):
        if self.unit == "s":
            s = self.surfaces[self._index(t)]
            return s, s
        return self.surfaces[self._index(x_front)], self.surfaces[self._index(x_rear)]

    def surface_sequence(self) -> tuple[Surface, ...]:
        """Every surface of the road, in the order the car meets them."""
        return self.surfaces

    def table(self) -> tuple[int, np.ndarray, np.ndarray]:
        """The road as numbers for the compiled plant.

        Returns
        -------
        (kind, changes, coefficients)
            :data:`IN_TIME` or :data:`IN_DISTANCE`; the changes ``(k,)`` [s or m];
            the tyre row of each surface ``(k + 1, ROW_SIZE)`` (``road._kernels``:
            Magic Formula coefficients or a ``.tir`` tyre).  A road without
            ``table`` is read through :meth:`surfaces_at` at every integration
            stage instead.
        """
        return (UNITS[self.unit], np.array(self.changes, dtype=float).reshape(-1),
                np.array([s.tyre_row() for s in self.surfaces], dtype=float))

    @property
    def name(self) -> str:
        """The road in the grammar of :func:`~dcee_abs.road.grammar.parse_road`."""
        parts = [self.surfaces[0].name]
        for s, c in zip(self.surfaces[1:], self.changes):
            parts.append(f"{s.name}@{c:g}{self.unit}")
        return "->".join(parts)


class UniformRoad(ChangingRoad):
    """One surface everywhere, all the time.

    Parameters
    ----------
    surface : Surface
    """

    def __init__(self, surface: Surface):
        super().__init__((surface,), (), "s")

    @property
    def surface(self) -> Surface:
        return self.surfaces[0]

    def __repr__(self):
        return f"UniformRoad({self.surface!r})"


class _OneChange(ChangingRoad):
    """Two surfaces and one change: ``before``, ``after`` and where it is (``at``)."""

    unit_of_change = "s"

    def __init__(self, before: Surface, after: Surface, at: float):
        super().__init__((before, after), (at,), self.unit_of_change)

    before = property(lambda self: self.surfaces[0])
    after = property(lambda self: self.surfaces[1])

    def __repr__(self):
        return f"{type(self).__name__}({self.before!r}, {self.after!r}, {self.changes[0]!r})"


class TimeSwitchRoad(_OneChange):
    """Surface ``before`` until time ``t_switch`` [s], then ``after``, under both axles.

    This is the paper's changing road (dry to wet at 0.5 s).
    """

    unit_of_change = "s"
    t_switch = property(lambda self: self.changes[0])


class DistanceSwitchRoad(_OneChange):
    """Surface ``before`` up to road position ``x_switch`` [m], ``after`` beyond it.

    ``x_switch`` is measured from the front axle's starting point: the front axle
    meets the new surface after travelling ``x_switch``, the rear axle one
    wheelbase later.
    """

    unit_of_change = "m"
    x_switch = property(lambda self: self.changes[0])


def as_road(road) -> Road:
    """A :class:`Road` from a road, a :class:`Surface` or a road string (the grammar
    of :func:`~dcee_abs.road.grammar.parse_road`)."""
    if isinstance(road, str):
        from .grammar import parse_road
        return parse_road(road)
    if isinstance(road, Surface) or hasattr(road, "tyre_row"):
        return UniformRoad(road)
    if hasattr(road, "surfaces_at"):
        return road
    raise InputError(f"not a road or surface: {road!r}")
