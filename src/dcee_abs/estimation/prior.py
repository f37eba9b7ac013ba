"""The prior of Section V and the physical set of the tyre parameters.

States: ``U ~ U[y0_U - 2, y0_U + 2]`` m/s, ``omega ~ U[y0_omega - 3.5, + 3.5]``
rad/s, around the first measurement.  Parameters: ``B ~ U[4, 21]``,
``C ~ U[1.2601, 1.601]``, ``D ~ U[0.2, 1.6]``, ``E ~ U[-12, 2]``.

Note the paper's range for E reaches 2, beyond the physical set ``E <= 1`` that
surfaces obey (:mod:`dcee_abs.road.surfaces`); particles drawn there stay in
the filter (they are simply unlikely), but moves are only accepted inside the
physical set ``B > 0, 0 < C <= 2, D > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..paper import PRIOR_RANGES, PRIOR_STATE_HALFWIDTH
from . import _kernels as kernels
from .particles import N_X


@dataclass(frozen=True)
class UniformPrior:
    """Independent uniform prior on the augmented state.

    Parameters
    ----------
    state_halfwidth : tuple of 3 floats
        Half-width around the first measurement of U [m/s], omega_f, omega_r [rad/s].
    B, C, D, E : tuple (low, high)
        Ranges of the Magic Formula coefficients [-].
    """

    state_halfwidth: tuple[float, float, float] = PRIOR_STATE_HALFWIDTH
    B: tuple[float, float] = PRIOR_RANGES["B"]
    C: tuple[float, float] = PRIOR_RANGES["C"]
    D: tuple[float, float] = PRIOR_RANGES["D"]
    E: tuple[float, float] = PRIOR_RANGES["E"]

    def sample_params(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 4)`` draws of ``[B, C, D, E]``."""
        lo, hi = self._box
        return lo + (hi - lo) * rng.random((n, 4))

    def contains(self, values: np.ndarray) -> np.ndarray:
        """Mask of particles whose parameters lie inside the prior's support."""
        lo, hi = self._box
        out = np.empty(len(values), dtype=np.bool_)
        kernels.inside_box(np.asarray(values, dtype=float), lo, hi, out)
        return out

    @cached_property
    def _box(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.array([self.B[0], self.C[0], self.D[0], self.E[0]]),
                np.array([self.B[1], self.C[1], self.D[1], self.E[1]]))

    def sample(self, y0: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 7)`` particles around the first measurement ``y0`` = [U, omega_f, omega_r]."""
        out = np.empty((n, N_X))
        half = np.asarray(self.state_halfwidth)
        out[:, :3] = y0 + half * (2.0 * rng.random((n, 3)) - 1.0)
        out[:, 3:] = self.sample_params(n, rng)
        return out


#: A box around SPEC 11's world (B 4-30, C 1.0-2.0, D 0.05-1.4, E -15-1), with
#: the paper's upper ends of D and E: the filter's second prior when it finds
#: itself lost (:class:`~dcee_abs.estimation.RegularizedParticleFilter`'s
#: ``wide_prior``).
WORLD_PRIOR = UniformPrior(B=(4.0, 30.0), C=(1.0, 2.0), D=(0.05, 1.6), E=(-15.0, 2.0))


def physical(values: np.ndarray) -> np.ndarray:
    """Mask of particles whose parameters are physical: ``B > 0, 0 < C <= 2, D > 0``."""
    out = np.empty(len(values), dtype=np.bool_)
    kernels.physical(np.asarray(values, dtype=float), out)
    return out
