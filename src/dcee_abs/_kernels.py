"""Compiled maths shared by the kernels: branch-free ``arctan``, ``sin``/``cos``, ``exp``.

The Magic Formula (eq. 8) costs two arc tangents and a sine per tyre, and its
slope a cosine; the estimator evaluates them for every particle at every
sub-step.  The pip build of numba calls the scalar C library for ``math.atan``
and ``math.sin`` (about 8 ns each here), which stops the compiler from
vectorising the particle loop.  These versions use only arithmetic and selects,
so LLVM turns a loop over particles into AVX/AVX-512 code (about 1-3 ns an
element), and they are accurate to about one unit in the last place.

* ``atan(x)``: with ``t = |x|``, ``atan(t) = pi/2 + atan(-1/t)`` above
  ``tan(3 pi/8)`` and ``pi/4 + atan((t - 1)/(t + 1))`` above ``tan(pi/8)``
  (one division either way), leaving ``|z| <= tan(pi/8)`` where
  ``atan(z) = z + z^3 g(z^2)``.  ``g`` is a degree-11
  polynomial: the Chebyshev fit of the Taylor series
  ``g(s) = sum_k (-1)^k s^(k-1) / (2k + 1)`` on ``[0, tan^2(pi/8)]`` (relative
  error of ``g`` below 1e-15, so the effect on ``atan`` is below 1e-16).
* ``sincos(x)``: Cody-Waite reduction by the nearest multiple of ``pi/2`` (two
  part constant), Taylor polynomials of degree 17 (sine) and 18 (cosine) on
  ``|r| <= pi/4`` (truncation below 1e-19), quadrant chosen by selects.  Meant
  for ``|x|`` up to a few hundred (the Magic Formula needs ``|x| <= pi``).

* ``exp(x)``: ``x = k ln 2 + r`` with ``|r| <= ln(2)/2`` (two-part ``ln 2``),
  Taylor polynomial of degree 13 (truncation below 1e-17), times ``2^k`` made
  from its bits; 0 below -708 and ``inf`` above 709.7.

Tests compare all three with numpy over wide ranges (``tests/unit/test_numerics.py``).

Every module named ``_kernels.py`` holds compiled code only; the Python API
sits in the modules beside it.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from .numerics import INLINE

_PI_2 = 1.5707963267948966
_PI_4 = 0.7853981633974483
_TAN_PI_8 = 0.41421356237309503
_TAN_3PI_8 = 2.414213562373095
# pi/2 split for Cody-Waite reduction: _PIO2_HI has 33 significant bits, so
# q * _PIO2_HI is exact for |q| < 2^20.
_PIO2_HI = 1.5707963267341256
_PIO2_LO = 6.077100506506192e-11
_TWO_OVER_PI = 0.6366197723675814

# g(s) of atan(z) = z + z^3 g(z^2), lowest power first (see module doc).
_G = (-0.33333333333333337, 0.19999999999996695, -0.14285714285014334, 0.11111111048946865,
      -0.09090906146204955, 0.07692224493801188, -0.06665178396969267, 0.05864989972559226,
      -0.05130145191825254, 0.04103106293357005, -0.023239102274234993, 0.003926551880255784)
_G_HORNER = _G[::-1]
# sin r = r (1 - s/3! + ... - s^8/17!) and cos r = 1 - s/2! + ... + s^9/18!, s = r^2;
# the polynomials in s without their leading term, highest power first.
_SIN = (2.8114572543455206e-15, -7.647163731819816e-13, 1.6059043836821613e-10,
        -2.505210838544172e-08, 2.7557319223985893e-06, -0.0001984126984126984,
        0.008333333333333333, -0.16666666666666666)
_COS = (-1.5619206968586225e-16, 4.779477332387385e-14, -1.1470745597729725e-11,
        2.08767569878681e-09, -2.755731922398589e-07, 2.48015873015873e-05,
        -0.001388888888888889, 0.041666666666666664, -0.5)


@njit(**INLINE)
def _horner(x, coefficients):
    """Polynomial in ``x``, coefficients highest power first (unrolled by the compiler)."""
    p = 0.0
    for c in coefficients:
        p = p * x + c
    return p


@njit(**INLINE)
def atan(x: float) -> float:
    """Arc tangent [rad], branch-free, one division (see module doc)."""
    t = abs(x)
    far = t > _TAN_3PI_8
    mid = t > _TAN_PI_8
    # z = t, (t - 1) / (t + 1) or -1 / t, all in [-tan(pi/8), tan(pi/8)].
    num = -1.0 if far else (t - 1.0 if mid else t)
    den = t if far else (t + 1.0 if mid else 1.0)
    z = num / den
    offset = _PI_2 if far else (_PI_4 if mid else 0.0)
    s = z * z
    r = offset + (z + z * s * _horner(s, _G_HORNER))
    return -r if x < 0.0 else r


@njit(**INLINE)
def sincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)``, branch-free, for ``|x|`` up to a few hundred radians."""
    q = math.floor(x * _TWO_OVER_PI + 0.5)
    r = (x - q * _PIO2_HI) - q * _PIO2_LO
    s = r * r
    sn = r + r * s * _horner(s, _SIN)
    cs = 1.0 + s * _horner(s, _COS)
    k = int(q) & 3
    odd = (k & 1) == 1
    sin_x = cs if odd else sn
    cos_x = sn if odd else cs
    sin_x = -sin_x if k >= 2 else sin_x
    cos_x = -cos_x if (k == 1 or k == 2) else cos_x
    return sin_x, cos_x


_LOG2E = 1.4426950408889634
_LN2_HI = 0.6931471803691238       # ln 2 with 28 significant bits: k * _LN2_HI is exact
_LN2_LO = 1.9082149292705877e-10
# Taylor series of exp r to r^13, highest power first.
_EXP = (1.6059043836821613e-10, 2.08767569878681e-09, 2.505210838544172e-08,
        2.755731922398589e-07, 2.7557319223985893e-06, 2.48015873015873e-05,
        0.0001984126984126984, 0.001388888888888889, 0.008333333333333333,
        0.041666666666666664, 0.16666666666666666, 0.5, 1.0, 1.0)


@intrinsic
def _bits_to_float(typingctx, bits):
    """Reinterpret an int64 as the float64 with the same bits."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


@njit(**INLINE)
def exp(x: float) -> float:
    """Exponential, branch-free (see module doc)."""
    xc = min(max(x, -708.0), 709.0)
    k = math.floor(xc * _LOG2E + 0.5)
    r = (xc - k * _LN2_HI) - k * _LN2_LO
    y = _horner(r, _EXP) * _bits_to_float((int(k) + 1023) << 52)
    y = 0.0 if x < -708.0 else y
    y = math.inf if x > 709.7 else y
    return y if x == x else x
