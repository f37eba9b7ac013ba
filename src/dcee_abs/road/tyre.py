"""Steady-state tyre: the Magic Formula (eq. 8) and the slip ratio (eq. 9).

One implementation of each, written for scalars and compiled with numba in
:mod:`dcee_abs.road._kernels` (``magic_formula_and_slope``, ``slip``); the
array functions here, :func:`magic_formula`, :func:`magic_formula_slope` and
:func:`slip_ratio`, are numpy ufuncs compiled from them, so the plant, the
estimator, the controllers and the plots all evaluate the same code.

Sign convention (SAE J670, the paper's): slip ``kappa = (omega R - U) / U`` is
negative under braking, and so is the friction coefficient it produces.  The ABS
literature's positive braking slip ``lam = -kappa`` is offered by
:func:`braking_slip` and is never used inside the core.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..numerics import as_floats
from ._kernels import (held_peak_share_of, magic_formula_and_slope, magic_formula_slope_ufunc,
                       magic_formula_ufunc, peak_slip, slip_ratio_ufunc)

#: Speed below which the slip denominator is held constant [m/s].
U_FLOOR = 0.5
#: Gauss-Hermite nodes and weights (probabilists', 7 points, weights summing to one)
#: of :func:`held_peak_share`'s average over the slip error.
_HELD_NODES, _HELD_WEIGHTS = np.polynomial.hermite_e.hermegauss(7)
_HELD_WEIGHTS = _HELD_WEIGHTS / _HELD_WEIGHTS.sum()
#: Slips :func:`held_peak_share` searches, from 0.3 to 1.2 times the peak slip.
HELD_PEAK_POINTS = 91


def magic_formula(kappa: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike,
                  E: ArrayLike) -> np.ndarray:
    """Friction coefficient of the Magic Formula, eq. (8).

    ``mu = D sin(C arctan(B kappa - E (B kappa - arctan(B kappa))))``

    Parameters
    ----------
    kappa : array_like
        Longitudinal slip ratio [-], negative under braking.
    B, C, D, E : array_like
        Stiffness, shape, peak and curvature factors [-]; broadcast against
        ``kappa`` (a leading particle axis works as it is).

    Returns
    -------
    numpy.ndarray
        Friction coefficient ``mu`` [-], same sign as ``kappa``.
    """
    return magic_formula_ufunc(*as_floats(kappa, B, C, D, E))


def slip_ratio(omega: ArrayLike, U: ArrayLike, R: float,
               u_floor: float = U_FLOOR) -> np.ndarray:
    """Longitudinal slip ratio, eq. (9), with a floor on the denominator.

    ``kappa = (omega R - U) / max(U, u_floor)``

    Parameters
    ----------
    omega : array_like
        Wheel spin speed [rad/s].
    U : array_like
        Longitudinal speed of the wheel centre over the ground [m/s].
    R : float
        Rolling radius [m].
    u_floor : float, optional
        Smallest denominator [m/s]; keeps the slip finite (and the wheel mode
        integrable) as the vehicle stops.  Default 0.5 m/s.

    Returns
    -------
    numpy.ndarray
        Slip ratio [-], negative under braking.
    """
    return slip_ratio_ufunc(*as_floats(omega, U, R, u_floor))


def braking_slip(kappa: ArrayLike) -> np.ndarray:
    """Positive braking slip ``lam = -kappa`` of the ABS literature [-]."""
    return -np.asarray(kappa, dtype=float)


def magic_formula_slope(kappa: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike,
                        E: ArrayLike) -> np.ndarray:
    """Derivative of the Magic Formula, d(mu)/d(kappa) of eq. (8) [-].

    With ``x = B kappa - E (B kappa - arctan(B kappa))``::

        d mu / d kappa = D C cos(C arctan x) / (1 + x^2) * B (1 - E + E / (1 + (B kappa)^2))

    Used by the estimator's semi-implicit wheel update; same broadcasting as
    :func:`magic_formula`.
    """
    return magic_formula_slope_ufunc(*as_floats(kappa, B, C, D, E))


def magic_formula_peak_slip(B: float, C: float, E: float, limit: float = 1.0) -> float:
    """Slip magnitude of the Magic Formula's largest friction [-] (positive; eq. 8), or
    ``limit`` [-] if the peak lies beyond it (one evaluation of ``phi`` then).

    With ``x = B kappa`` and ``phi(x) = x - E (x - atan x)`` the friction is
    ``D sin(C atan(phi))``, largest where ``C atan(phi) = pi / 2``, that is
    ``phi = tan(pi / (2 C))``.  For ``E <= 1`` ``phi`` rises with ``x`` and the
    peak is that root (found by bisection, 32 halvings); for ``E > 1`` ``phi`` is
    largest at ``x = 1 / sqrt(E - 1)``, which is the peak if ``phi`` stays below
    the root's value.  ``C <= 1``: the friction rises to full slip (1 returned).
    Scalar, compiled (:func:`dcee_abs.road._kernels.peak_slip`, about 1 us), for
    controllers that need it each period.
    """
    return peak_slip(float(B), float(C), float(E), float(limit))


def friction_behind_peak(B: float, C: float, E: float, factor: float = 2.0,
                         peak: float | None = None) -> float:
    """The friction of the Magic Formula curve (eq. 8) at ``factor`` times its peak
    slip, as a share of its peak ``D`` [-]: how far the curve falls behind its peak.

    The paper's roads keep most of it at twice the peak slip (dry 0.87, wet 0.92,
    snow 0.98); a sharp curve of SPEC 11's world (C near 2, E near -10, peak slip
    0.025) keeps 0.6, and a wheel driven past its peak there runs on to lock.  1 for
    a curve without a peak within full slip (:func:`magic_formula_peak_slip`
    returns 1 there).  Scalar, in plain Python around the compiled eq. (8).

    Parameters
    ----------
    B, C, E : float
        Magic Formula coefficients [-] (D cancels).
    factor : float
        Multiple of the peak slip at which the friction is taken [-] (> 1).
    peak : float or None
        The curve's peak slip [-] if the caller has it already
        (:func:`magic_formula_peak_slip` of the same ``B, C, E``); None: found here.

    Returns
    -------
    float
        ``mu(factor k*) / D`` [-], at most 1.

    Raises
    ------
    ValueError
        For a ``factor`` that is not a finite number above 1.
    """
    if not (factor > 1.0 and math.isfinite(factor)):
        raise ValueError(f"factor {factor!r} must be a finite multiple of the peak slip > 1")
    if peak is None:
        peak = magic_formula_peak_slip(B, C, E)
    if peak >= 1.0:
        return 1.0
    return float(magic_formula_and_slope(factor * peak, float(B), float(C), 1.0, float(E))[0])


def held_peak_share(B: float, C: float, E: float, sigma: float) -> float:
    """The share of the peak friction ``D`` a wheel can hold when its slip is known only
    to within a Gaussian error of standard deviation ``sigma`` [-].

    ``max_k E[mu(k + eps)] / D`` with ``eps ~ N(0, sigma^2)`` and ``mu`` the Magic
    Formula of eq. (8): the best mean friction of a wheel held at slip ``k`` that in
    truth sits at ``k + eps``.  A broad peak (the paper's dry curve, peak slip 0.15)
    loses almost nothing to an error of 0.005 (share 0.9992); a pointed one (C 1.85,
    E -15, peak slip 0.025) a few per cent, and the best slip to hold lies left of
    its peak, away from the fall.  The average is over 7 Gauss-Hermite points and the
    maximum over :data:`HELD_PEAK_POINTS` (91) slips from 0.3 to 1.2 times the peak slip
    (compiled; a few microseconds).

    Parameters
    ----------
    B, C, E : float
        Magic Formula coefficients [-] (D cancels).
    sigma : float
        Standard deviation of the slip error [-] (0: the share is 1).

    Returns
    -------
    float
        The share, in (0, 1].
    """
    if not sigma > 0.0:
        return 1.0
    peak = magic_formula_peak_slip(B, C, E)
    return float(held_peak_share_of(float(B), float(C), float(E), peak, float(sigma),
                                    _HELD_NODES, _HELD_WEIGHTS, HELD_PEAK_POINTS))
