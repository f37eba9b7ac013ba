"""Compiled tyre: the Magic Formula (eq. 8) and the slip ratio (eq. 9) for scalars.

The one implementation of each; the plant, the estimator and DCEE call them
from their kernels, and :mod:`dcee_abs.road.tyre` offers them as numpy ufuncs
(compiled from the same functions below).
"""

from __future__ import annotations

import math

from numba import njit, vectorize

from .._kernels import atan, sincos
from ..numerics import INLINE, MATHS, STRICT as KERNEL_STRICT, UFUNC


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


@njit(**MATHS)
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


@njit(**MATHS)
def held_peak_share_of(B: float, C: float, E: float, peak: float, sigma: float, nodes,
                       weights, points: int) -> float:
    """``max_k E[mu(k + eps)] / D`` over ``points`` slips from 0.3 to 1.2 times ``peak``
    (capped at slip 1), ``eps ~ N(0, sigma^2)`` by the Gauss-Hermite ``nodes`` and
    ``weights`` (probabilists', weights summing to one); eq. (8) with D = 1."""
    best = -1.0
    for i in range(points):
        k = min(peak * (0.3 + 0.9 * i / (points - 1)), 1.0)
        acc = 0.0
        for q in range(nodes.size):
            acc += weights[q] * magic_formula_and_slope(k + sigma * nodes[q], B, C, 1.0, E)[0]
        best = max(best, acc)
    return min(best, 1.0)


@njit(**KERNEL_STRICT)
def peak_slip(B: float, C: float, E: float, limit: float) -> float:
    """Slip magnitude of the Magic Formula's largest friction [-], at most ``limit``
    (the method: :func:`dcee_abs.road.tyre.magic_formula_peak_slip`).

    Plain IEEE arithmetic and the C library's ``atan`` and ``tan`` (not the
    branch-free versions), so that it returns the number the Python bisection of
    0.9.22 and before gave (equal on 200 000 random curves): DCEE finds this each
    period, in about 1 us here against 6 us in Python.
    """
    if not (B > 0.0 and C > 1.0):
        return 1.0
    target = math.tan(math.pi / (2.0 * C))
    limit = min(limit, 1.0)
    hi = min(1.0 / math.sqrt(E - 1.0), B * limit) if E > 1.0 else B * limit
    if hi - E * (hi - math.atan(hi)) <= target:   # the fold (E > 1), or beyond the limit
        return min(hi / B, limit)
    lo = 0.0
    for _ in range(32):                           # phi(x) = x - E (x - atan x) rises here
        mid = 0.5 * (lo + hi)
        if mid - E * (mid - math.atan(mid)) < target:
            lo = mid
        else:
            hi = mid
    return min(0.5 * (lo + hi) / B, limit)


# ------------------------------------------- Pacejka pure longitudinal force
# A tyre of a property file (road/tir.py) packed for the compiled force, in this
# order (the scale factors folded in where they only multiply):
(Q_FZ0,        # LFZO FNOMIN [N]
 Q_CX,         # PCX1 LCX
 Q_PDX1, Q_PDX2,
 Q_MU_SCALE,   # (1 + PPX3 dpi + PPX4 dpi^2) LMUX
 Q_PEX1, Q_PEX2, Q_PEX3, Q_PEX4, Q_LEX,
 Q_PKX1, Q_PKX2, Q_PKX3,
 Q_K_SCALE,    # (1 + PPX1 dpi + PPX2 dpi^2) LKX
 Q_PHX1, Q_PHX2, Q_LHX,
 Q_PVX1, Q_PVX2,
 Q_SV_SCALE,   # LVX LMUX
 ) = range(20)
N_Q = 20


@njit(**INLINE)
def pacejka_coefficients(kappa, Fz, q):
    """``(kx, B, C, D, E, SHx, SVx / Fz)`` of the pure longitudinal Magic Formula at
    slip ``kappa`` and load ``Fz`` > 0 (Pacejka 2012, eqs. 4.E9-4.E18, camber 0;
    the formulas are in ``dcee_abs.road.tir``): the paper's four coefficients of
    eq. (8) at this load, the shifted slip ``kx = kappa + SHx`` and the shifts."""
    fz0 = q[Q_FZ0]
    dfz = (Fz - fz0) / fz0
    SHx = (q[Q_PHX1] + q[Q_PHX2] * dfz) * q[Q_LHX]                        # 4.E17
    kx = kappa + SHx                                                      # 4.E10
    C = q[Q_CX]                                                           # 4.E11
    mux = (q[Q_PDX1] + q[Q_PDX2] * dfz) * q[Q_MU_SCALE]                    # 4.E13
    sign = 1.0 if kx > 0.0 else (-1.0 if kx < 0.0 else 0.0)
    E = min((q[Q_PEX1] + q[Q_PEX2] * dfz + q[Q_PEX3] * dfz * dfz)
            * (1.0 - q[Q_PEX4] * sign) * q[Q_LEX], 1.0)                    # 4.E14
    Kx = (q[Q_PKX1] + q[Q_PKX2] * dfz) * math.exp(q[Q_PKX3] * dfz) * q[Q_K_SCALE]  # 4.E15 / Fz
    CD = C * mux
    B = Kx / CD if CD != 0.0 else 0.0                                     # 4.E16
    sv = (q[Q_PVX1] + q[Q_PVX2] * dfz) * q[Q_SV_SCALE]                     # 4.E18 / Fz
    return kx, B, C, mux, E, SHx, sv


@njit(**INLINE)
def pacejka_fx0(kappa, Fz, q):
    """Pure longitudinal force ``Fx0`` [N] (4.E9) at slip ``kappa`` and load ``Fz`` [N];
    0 without load."""
    if not Fz > 0.0:
        return 0.0
    kx, B, C, D, E, _, sv = pacejka_coefficients(kappa, Fz, q)
    return (magic_formula_and_slope(kx, B, C, D, E)[0] + sv) * Fz


@njit(**KERNEL_STRICT)
def pacejka_fx0_array(kappa, Fz, q, out):
    for i in range(kappa.size):
        out[i] = pacejka_fx0(kappa[i], Fz[i], q)


@njit(**KERNEL_STRICT)
def pacejka_coefficients_of(kappa, Fz, q):
    """:func:`pacejka_coefficients`, callable from Python."""
    return pacejka_coefficients(kappa, Fz, q)


# ---------------------------------------------------- a tyre row of a road
# Every surface a road holds is one row of a table for the compiled plant:
# ROW_KIND, then either B, C, D, E (MAGIC_FORMULA, eq. 8 at any load) or the
# packed Pacejka constants above (PACEJKA, load-dependent).
ROW_KIND = 0
ROW_DATA = 1
MAGIC_FORMULA, PACEJKA = 0.0, 1.0
ROW_SIZE = ROW_DATA + N_Q


@njit(**INLINE)
def tyre_force(kappa, Fz, row):
    """``(mu, Fx)`` of one tyre on the surface of ``row`` at slip ``kappa``, load ``Fz``."""
    if row[ROW_KIND] == MAGIC_FORMULA:
        mu = magic_formula_and_slope(kappa, row[ROW_DATA], row[ROW_DATA + 1],
                                     row[ROW_DATA + 2], row[ROW_DATA + 3])[0]   # eq. (8)
        return mu, mu * Fz
    Fx = pacejka_fx0(kappa, Fz, row[ROW_DATA:])
    return (Fx / Fz if Fz > 0.0 else 0.0), Fx
