"""Compiled tyre: the Magic Formula (eq. 8) and the slip ratio (eq. 9) for scalars.

The one implementation of each; the plant, the estimator and DCEE call them
from their kernels, and :mod:`dcee_abs.road.tyre` offers them as numpy ufuncs
(compiled from the same functions below).
"""

from __future__ import annotations

from numba import njit, vectorize

from .._kernels import atan, sincos
from ..numerics import INLINE, UFUNC


@njit(**INLINE)
def slip(omega: float, U: float, R: float, u_floor: float) -> float:
    """Eq. (9): ``kappa = (omega R - U) / max(U, u_floor)``, negative under braking.

    Written as a product with the reciprocal of the denominator, so that a
    kernel asking for the slips of both wheels of an axle over the same ground
    speed (and :func:`slip_per_spin`) shares one division.
    """
    return (omega * R - U) * (1.0 / max(U, u_floor))


@njit(**INLINE)
def slip_per_spin(U: float, R: float, u_floor: float) -> float:
    """``d kappa / d omega`` of eq. (9): ``R / max(U, u_floor)`` [s/rad]."""
    return R * (1.0 / max(U, u_floor))


@njit(**INLINE)
def magic_formula_and_slope(kappa: float, B: float, C: float, D: float,
                            E: float) -> tuple[float, float]:
    """``(mu, d mu / d kappa)`` of eq. (8) for scalars.

    With ``x = B kappa - E (B kappa - arctan(B kappa))``::

        mu        = D sin(C arctan x)                                   # eq. (8)
        d mu / dk = D C cos(C arctan x) / (1 + x^2) * B (1 - E + E / (1 + (B kappa)^2))

    (the slope evaluated over one common denominator: a single division).
    """
    bk = B * kappa
    x = bk - E * (bk - atan(bk))
    sn, cs = sincos(C * atan(x))
    mu = D * sn
    q = 1.0 + bk * bk
    dmu = D * C * cs * B * ((1.0 - E) * q + E) / ((1.0 + x * x) * q)
    return mu, dmu


@vectorize(**UFUNC)
def magic_formula_ufunc(kappa, B, C, D, E):
    return magic_formula_and_slope(kappa, B, C, D, E)[0]


@vectorize(**UFUNC)
def magic_formula_slope_ufunc(kappa, B, C, D, E):
    return magic_formula_and_slope(kappa, B, C, D, E)[1]


@vectorize(**UFUNC)
def slip_ratio_ufunc(omega, U, R, u_floor):
    return slip(omega, U, R, u_floor)
