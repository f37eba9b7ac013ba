"""The road grammar: one text form of every road, read in one place.

::

    road     := surface ( "->" surface "@" number unit )*
    surface  := "dry" | "wet" | "snow" | B "," C "," D "," E
              | "tir:" PATH [ "*" SCALE ]   (a .tir tyre file, LMUX times SCALE)
    unit     := "s"        (time from the start of braking, both axles at once)
              | "m"        (road travelled by the front axle; the rear meets it
                            a wheelbase later)

Examples: ``dry``, ``8,1.5,0.9,-1``, ``dry->wet@0.5s``, ``dry->wet@9m``,
``dry->wet@0.5s->snow@1.5s``, ``tir:Sedan.tir*0.6``,
``tir:Sedan.tir->tir:Sedan.tir*0.3@0.5s``.  The changes of one road are all in time or all
in distance, each finite, ``>= 0`` and later than the one before.  Names are
case-insensitive and blanks around the parts are ignored.

:func:`parse_road` is the one validator behind ``dcee-abs run --surface``,
campaign files, ``reproduce`` and the studies: each accepts and rejects the
same texts with the same message (an :class:`~dcee_abs.errors.InputError`
naming the bad part).
"""

from __future__ import annotations

import math

from ..errors import InputError
from .schedule import ChangingRoad, DistanceSwitchRoad, TimeSwitchRoad, UniformRoad
from .surfaces import PRESETS, Surface


def parse_surface(text: str) -> Surface:
    """A surface from a preset name (``dry``, ``wet``, ``snow``), ``"B,C,D,E"`` or
    ``"tir:PATH[*SCALE]"`` (a :class:`~dcee_abs.road.tir.TirSurface`).

    Raises
    ------
    InputError
        For an unknown name, a malformed list or non-physical coefficients.
    """
    if not isinstance(text, str):
        raise InputError(f"surface {text!r} must be a string: dry, wet, snow or B,C,D,E")
    if text.strip().lower().startswith("tir:"):
        return _tir_surface(text.strip())
    key = text.strip().lower()
    if key in PRESETS:
        return PRESETS[key]
    parts = [p.strip() for p in key.split(",")]
    if len(parts) != 4:
        raise InputError(f"unknown surface {text.strip()!r}: use dry, wet, snow or B,C,D,E")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"surface {text.strip()!r} is not four numbers B,C,D,E") from None
    return Surface(*values)


def _tir_surface(text: str):
    from .tir import TirSurface, read_tir
    spec = text[4:].strip()
    path, star, scale_text = spec.rpartition("*")
    scale = 1.0
    if star:
        try:
            scale = float(scale_text)
        except ValueError:
            path, scale_text = spec, ""          # a '*' in the file name, no scale
        else:
            if not (math.isfinite(scale) and scale > 0):
                raise InputError(f"surface {text!r}: friction scale {scale_text.strip()!r} "
                                 "must be a finite number > 0")
    else:
        path = spec
    if not path.strip():
        raise InputError(f"surface {text!r} names no tyre file: tir:FILE.tir[*SCALE]")
    return TirSurface(read_tir(path.strip()), scale, name=text)


def _change(text: str, road: str) -> tuple[Surface, float, str]:
    """``surface@<number><unit>`` of a chain: the surface, the value and the unit."""
    surface, at, where = text.rpartition("@")
    if not at or not surface.strip():
        raise InputError(f"road {road!r}: {text.strip()!r} needs SURFACE@<number>s or "
                         "SURFACE@<number>m")
    where = where.strip().lower()
    unit = where[-1:]
    if unit not in ("s", "m"):
        raise InputError(f"road {road!r}: change {where!r} needs a unit, s (seconds) or "
                         "m (metres)")
    try:
        value = float(where[:-1])
    except ValueError:
        raise InputError(f"road {road!r}: {where[:-1]!r} is not a number") from None
    if not (math.isfinite(value) and value >= 0):
        what = "switch time" if unit == "s" else "switch distance"
        raise InputError(f"road {road!r}: {what} {where!r} must be a finite number >= 0")
    return parse_surface(surface), value, unit


def parse_road(text: str) -> ChangingRoad:
    """A road from its text form (module doc).

    Returns a :class:`UniformRoad` for one surface, a :class:`TimeSwitchRoad`
    or :class:`DistanceSwitchRoad` for one change, and a :class:`ChangingRoad`
    for a chain.

    Raises
    ------
    InputError
        Naming the part of ``text`` that is wrong.
    """
    if not isinstance(text, str):
        raise InputError(f"road {text!r} must be a string such as dry, 8,1.5,0.9,-1 or "
                         "dry->wet@0.5s")
    road = text.strip()
    pieces = road.split("->")
    first = parse_surface(pieces[0])
    if len(pieces) == 1:
        return UniformRoad(first)
    surfaces, changes, units = [first], [], set()
    for piece in pieces[1:]:
        surface, value, unit = _change(piece, road)
        surfaces.append(surface)
        changes.append(value)
        units.add(unit)
    if len(units) > 1:
        raise InputError(f"road {road!r}: the changes of one road are all in time (s) or "
                         "all in distance (m)")
    unit = units.pop()
    for a, b in zip(changes, changes[1:]):
        if not b > a:
            raise InputError(f"road {road!r}: each change must come after the one before "
                             f"({b:g}{unit} after {a:g}{unit})")
    if len(surfaces) == 2:
        cls = TimeSwitchRoad if unit == "s" else DistanceSwitchRoad
        return cls(surfaces[0], surfaces[1], changes[0])
    return ChangingRoad(tuple(surfaces), tuple(changes), unit)
