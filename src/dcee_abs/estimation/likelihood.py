"""Gaussian measurement likelihood with the sensor covariance (eq. 10, Section V).

``y = x + V``, ``V ~ N(0, diag(0.2, 0.5, 0.5))``.  Missing or non-finite
components of a measurement are left out of the product; a measurement with
none left is not used at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from ..numerics import KERNEL

from ..sensors import PAPER_NOISE_VARIANCE


@dataclass(frozen=True)
class GaussianLikelihood:
    """Independent Gaussian noise on ``[U, omega_f, omega_r]``.

    Parameters
    ----------
    variance : tuple of 3 floats
        Noise variances [m^2/s^2, rad^2/s^2, rad^2/s^2].
    """

    variance: tuple[float, float, float] = PAPER_NOISE_VARIANCE

    def usable(self, y: np.ndarray) -> np.ndarray:
        """Mask of the finite components of ``y``."""
        return np.isfinite(np.asarray(y, dtype=float))

    def log_likelihood(self, states: np.ndarray, y: np.ndarray) -> np.ndarray:
        """``log p(y | x_i)`` up to a constant, per particle.

        Parameters
        ----------
        states : ndarray (n, 3)
            Particle states ``[U, omega_f, omega_r]``.
        y : ndarray (3,)
            Measurement; non-finite components are skipped.

        Returns
        -------
        ndarray (n,)
        """
        out = np.empty(states.shape[0])
        _gaussian_log_likelihood(np.asarray(states, dtype=float), np.asarray(y, dtype=float),
                                 self._inv_var, out)
        return out

    @cached_property
    def _inv_var(self) -> np.ndarray:
        return 1.0 / np.asarray(self.variance, dtype=float)


@njit(**KERNEL)
def _gaussian_log_likelihood(states, y, inv_var, out):
    # A non-finite component of y is left out (weight 0).
    w = np.empty(3)
    yy = np.empty(3)
    for j in range(3):
        ok = math.isfinite(y[j])
        w[j] = inv_var[j] if ok else 0.0
        yy[j] = y[j] if ok else 0.0
    for i in range(states.shape[0]):
        acc = 0.0
        for j in range(3):
            r = states[i, j] - yy[j]
            acc += r * r * w[j]
        out[i] = -0.5 * acc
