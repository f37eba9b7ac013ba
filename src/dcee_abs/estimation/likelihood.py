"""Gaussian measurement likelihood with the sensor covariance (eq. 10, Section V).

``y = x + V``, ``V ~ N(0, diag(0.2, 0.5, 0.5))``.  Missing or non-finite
components of a measurement are left out of the product; a measurement with
none left is not used at all.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..sensors import PAPER_NOISE_VARIANCE
from . import _kernels as kernels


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

    def log_likelihood(self, states: np.ndarray, y: np.ndarray,
                       scale: np.ndarray | None = None) -> np.ndarray:
        """``log p(y | x_i)`` up to a constant, per particle.

        Parameters
        ----------
        states : ndarray (n, 3)
            Particle states ``[U, omega_f, omega_r]``.
        y : ndarray (3,)
            Measurement; non-finite components are skipped.
        scale : ndarray (3,), optional
            This measurement's variances as multiples of :attr:`variance` (a
            reading the sensor itself knows to be less sure, such as an old
            toothed-ring reading) [-].

        Returns
        -------
        ndarray (n,)
        """
        out = np.empty(states.shape[0])
        inv_var = self._inv_var if scale is None else self._inv_var / scale
        kernels.gaussian_log_likelihood(np.asarray(states, dtype=float),
                                        np.asarray(y, dtype=float), inv_var, out)
        return out

    @cached_property
    def _inv_var(self) -> np.ndarray:
        return 1.0 / np.asarray(self.variance, dtype=float)
