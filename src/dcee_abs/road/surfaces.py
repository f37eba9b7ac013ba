"""Road surfaces: Magic Formula coefficient sets, the paper's presets, parsing.

A :class:`Surface` is four Magic Formula coefficients (eq. 8) with a name.  The
presets are the paper's Table 2.  Users bring their own as ``"B,C,D,E"``
(read by :func:`dcee_abs.road.grammar.parse_surface`).

Physical range (checked on construction; an :class:`~dcee_abs.errors.InputError`
names the bad value):

* ``B > 0`` and ``D > 0``: a tyre that brakes, with positive slip stiffness.
* ``0 < C <= 2``: with ``C > 2`` the friction changes sign at large slip (the
  braking force would push the car forward).
* ``E <= 1``: Pacejka's condition; with ``E > 1`` the curve folds back near zero
  slip.
* every coefficient finite.

The peak friction and the optimal slip are found numerically over braking slip
in ``[-1, 0]`` (for ``C >= 1`` the peak equals ``D``; for ``C < 1`` there is no
interior peak and the largest friction is at full lock).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import InputError
from ..paper import TABLE_2
from ._kernels import MAGIC_FORMULA, ROW_DATA, ROW_KIND, ROW_SIZE
from .tyre import magic_formula


@dataclass(frozen=True)
class Surface:
    """A road surface as Magic Formula coefficients.

    Parameters
    ----------
    B : float
        Stiffness factor [-].
    C : float
        Shape factor [-].
    D : float
        Peak factor [-]: the peak friction coefficient when ``C >= 1``.
    E : float
        Curvature factor [-].
    name : str, optional
        Label for tables and plots; ``"B,C,D,E"`` if not given.
    """

    B: float
    C: float
    D: float
    E: float
    name: str = ""

    def __post_init__(self) -> None:
        for field in ("B", "C", "D", "E"):
            value = getattr(self, field)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"surface coefficient {field}={value!r} is not a finite number")
            object.__setattr__(self, field, float(value))
        if self.B <= 0:
            raise InputError(f"surface coefficient B={self.B:g} must be > 0 (slip stiffness)")
        if self.D <= 0:
            raise InputError(f"surface coefficient D={self.D:g} must be > 0 (peak friction)")
        if not 0 < self.C <= 2:
            raise InputError(f"surface coefficient C={self.C:g} must be in (0, 2] "
                             "(above 2 the friction reverses sign at large slip)")
        if self.E > 1:
            raise InputError(f"surface coefficient E={self.E:g} must be <= 1 "
                             "(above 1 the curve folds back near zero slip)")
        if not self.name:
            object.__setattr__(self, "name", f"{self.B:g},{self.C:g},{self.D:g},{self.E:g}")

    @property
    def coefficients(self) -> tuple[float, float, float, float]:
        """``(B, C, D, E)`` [-]."""
        return (self.B, self.C, self.D, self.E)

    def mu(self, kappa):
        """Friction coefficient at slip ``kappa`` [-] (eq. 8), vectorised."""
        return magic_formula(kappa, self.B, self.C, self.D, self.E)

    @property
    def optimal_slip(self) -> float:
        """Slip of largest braking friction [-] (negative)."""
        return _peak(self.coefficients)[0]

    #: The curve is the same at every tyre load (a ``.tir`` surface's is not).
    load_dependent = False

    def coefficients_at(self, Fz: float) -> tuple[float, float, float, float]:
        """``(B, C, D, E)`` at tyre load ``Fz`` [N]: the same at every load."""
        return self.coefficients

    def peak_friction_at(self, Fz: float) -> float:
        """:attr:`peak_friction` (at every tyre load ``Fz`` [N])."""
        return self.peak_friction

    def optimal_slip_at(self, Fz: float) -> float:
        """:attr:`optimal_slip` (at every tyre load ``Fz`` [N])."""
        return self.optimal_slip

    def tyre_row(self) -> np.ndarray:
        """The surface as a row of a road table for the compiled plant."""
        row = np.zeros(ROW_SIZE)
        row[ROW_KIND] = MAGIC_FORMULA
        row[ROW_DATA:ROW_DATA + 4] = self.coefficients
        return row

    @property
    def peak_friction(self) -> float:
        """Largest braking friction coefficient magnitude [-] (positive)."""
        return _peak(self.coefficients)[1]


@lru_cache(maxsize=256)
def _peak(coefficients: tuple[float, float, float, float]) -> tuple[float, float]:
    B, C, D, E = coefficients
    grid = np.linspace(-1.0, 0.0, 2001)
    mu = magic_formula(grid, B, C, D, E)
    i = int(np.argmin(mu))
    if i == 0:  # no interior peak: the most friction is at full lock
        return -1.0, float(-mu[0])
    lo, hi = grid[i - 1], grid[min(i + 1, grid.size - 1)]
    from scipy.optimize import minimize_scalar     # here: it costs 0.1 s to import
    res = minimize_scalar(lambda k: float(magic_formula(k, B, C, D, E)),
                          bounds=(lo, hi), method="bounded", options={"xatol": 1e-9})
    return float(res.x), float(-res.fun)


#: Table 2 of the paper (:data:`dcee_abs.paper.TABLE_2`).
DRY = Surface(*TABLE_2["dry"], "dry")
WET = Surface(*TABLE_2["wet"], "wet")
SNOW = Surface(*TABLE_2["snow"], "snow")

PRESETS: dict[str, Surface] = {s.name: s for s in (DRY, WET, SNOW)}


@dataclass(frozen=True)
class SurfaceDistribution:
    """Surfaces drawn at random from ranges of the Magic Formula coefficients (SPEC 11).

    ``B``, ``C`` and ``E`` uniform on their ranges, ``D`` log-uniform (grip from
    ice to dry asphalt spans a factor of 28), and a draw whose peak lies outside
    ``peak_slip`` (braking slip magnitude) drawn again.  Each surface is named by
    its coefficients rounded to six significant digits, ``"B,C,D,E"``, which is
    also its text in the road grammar: the name alone reproduces the surface.

    Parameters
    ----------
    name : str
    B, C, E : (float, float)
        Uniform ranges [-].
    D : (float, float)
        Log-uniform range of the peak factor [-].
    peak_slip : (float, float)
        Accepted magnitudes of the optimal slip [-].
    """

    name: str
    B: tuple[float, float] = (4.0, 30.0)
    C: tuple[float, float] = (1.0, 2.0)
    D: tuple[float, float] = (0.05, 1.4)
    E: tuple[float, float] = (-15.0, 1.0)
    peak_slip: tuple[float, float] = (0.02, 0.5)

    def sample(self, n: int, rng: np.random.Generator) -> list[Surface]:
        """``n`` surfaces, drawn from ``rng`` only (the same seed, the same surfaces)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"sample size {n!r} must be an integer >= 1")
        out: list[Surface] = []
        tries = 0
        while len(out) < n:
            tries += 1
            if tries > 100 * n + 1000:
                raise InputError(f"distribution {self.name!r}: too few draws have their "
                                 f"peak slip in {self.peak_slip}")
            u = rng.random(4)
            B = self.B[0] + (self.B[1] - self.B[0]) * u[0]
            C = self.C[0] + (self.C[1] - self.C[0]) * u[1]
            D = self.D[0] * (self.D[1] / self.D[0]) ** u[2]
            E = self.E[0] + (self.E[1] - self.E[0]) * u[3]
            text = ",".join(f"{x:.6g}" for x in (B, C, D, E))
            s = Surface(*(float(x) for x in text.split(",")))
            if self.peak_slip[0] <= -s.optimal_slip <= self.peak_slip[1]:
                out.append(s)
        return out


#: The world of SPEC 11: every road from ice to dry, tyre curves outside the paper's prior.
WORLD = SurfaceDistribution("world")
#: Ice-like roads (peak friction 0.05-0.15), the world's ranges otherwise.
ICE = SurfaceDistribution("ice", D=(0.05, 0.15))
#: Distributions by name, for campaign files (``from = "world"``).
DISTRIBUTIONS: dict[str, SurfaceDistribution] = {d.name: d for d in (WORLD, ICE)}
