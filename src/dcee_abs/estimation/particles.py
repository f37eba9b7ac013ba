"""The particle set: an ``(n, 7)`` array of augmented states and their log-weights.

Each row is ``chi = [U, omega_f, omega_r, B, C, D, E]`` (Section III): body speed
[m/s], front and rear wheel spin [rad/s] and the four Magic Formula coefficients
[-].  The particle axis is first and the array is kept C-contiguous.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _kernels as kernels

#: Names of the columns of a particle array.
FIELDS = ("U", "omega_f", "omega_r", "B", "C", "D", "E")
#: Column of each field (the kernels' ``I_*`` indices).
COL = dict(zip(FIELDS, (kernels.I_U, kernels.I_WF, kernels.I_WR, kernels.I_B, kernels.I_C,
                        kernels.I_D, kernels.I_E)))
#: Columns of the vehicle state and of the tyre parameters.
STATE = slice(0, 3)
PARAMS = slice(3, 7)
N_X = len(FIELDS)


@dataclass
class ParticleSet:
    """Particles and their log-weights.

    Attributes
    ----------
    values : ndarray (n, 7)
        Augmented states, one row per particle (see :data:`FIELDS`).
    log_weights : ndarray (n,)
        Unnormalised log-weights.
    """

    values: np.ndarray
    log_weights: np.ndarray

    def __post_init__(self):
        self.values = np.ascontiguousarray(self.values, dtype=float)
        self.log_weights = np.asarray(self.log_weights, dtype=float)
        if self.values.ndim != 2 or self.values.shape[1] != N_X:
            raise ValueError(f"particle values must be (n, {N_X}), got {self.values.shape}")
        if self.log_weights.shape != (self.values.shape[0],):
            raise ValueError("one log-weight per particle")

    @classmethod
    def uniform(cls, values: np.ndarray) -> "ParticleSet":
        """Equally weighted particles."""
        return cls(values, np.zeros(len(values)))

    @property
    def n(self) -> int:
        return self.values.shape[0]

    def field(self, name: str) -> np.ndarray:
        """One column by name (a view), e.g. ``field("D")``."""
        return self.values[:, COL[name]]

    @property
    def weights(self) -> np.ndarray:
        """Normalised weights ``W_i`` (sum to one)."""
        return np.exp(self.log_weights - logsumexp(self.log_weights))

    def normalise(self) -> None:
        """Shift the log-weights so that the weights sum to one."""
        self.log_weights -= logsumexp(self.log_weights)

    def n_eff(self) -> float:
        """Effective sample size, eq. (18): ``1 / sum W_i^2``."""
        return effective_sample_size(self.weights)

    def mean(self) -> np.ndarray:
        """Weighted mean, eq. (17), (7,)."""
        return weighted_mean(self.values, self.weights)

    def covariance(self) -> np.ndarray:
        """Weighted covariance of eq. (22), (7, 7)."""
        return weighted_covariance(self.values, self.weights)


def logsumexp(log_w: np.ndarray) -> float:
    """``log sum exp(log_w)``, stable; ``-inf`` when every entry is ``-inf``."""
    m = float(np.max(log_w))
    if not np.isfinite(m):
        return m
    return m + float(np.log(np.sum(np.exp(log_w - m))))


def effective_sample_size(weights: np.ndarray) -> float:
    """``N_eff = 1 / sum w_i^2`` of normalised weights, eq. (18)."""
    return float(kernels.effective_sample_size_of(np.ascontiguousarray(weights, dtype=float)))


def weighted_mean(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``sum_i W_i chi_i`` of normalised weights, eq. (17), per column ``(d,)``.

    Compiled, so that the filter's step never calls into BLAS (whose thread pool
    wakes up for a matrix-vector product of this size, at a cost of several
    microseconds, and fights for the cores when runs go in parallel).
    """
    values = np.ascontiguousarray(values, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    out = np.zeros(values.shape[1])
    kernels.weighted_mean_into(values, np.ascontiguousarray(weights, dtype=float), out, 0)
    return out


def weighted_variance(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``sum_i W_i (chi_i - mean)^2`` of normalised weights, per column ``(d,)``
    (a 1-D ``values`` is one column)."""
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    mean, var = np.empty(values.shape[1]), np.empty(values.shape[1])
    kernels.weighted_moments(values, np.ascontiguousarray(weights, dtype=float), mean, var)
    return var


def weighted_covariance(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted covariance of eq. (22).

    ``S = n/(n-1) * (1 / sum W) * sum_i W_i (chi_i - mu)(chi_i - mu)^T`` with
    ``mu`` the weighted mean.

    Parameters
    ----------
    values : ndarray (n, d)
    weights : ndarray (n,)
        Non-negative weights (normalised or not).
    """
    values = np.ascontiguousarray(values, dtype=float)
    weights = np.ascontiguousarray(weights, dtype=float)
    if values.ndim != 2 or weights.shape != (values.shape[0],):
        raise ValueError(f"values {values.shape} and weights {weights.shape} do not match")
    return kernels.weighted_mean_cov(values, weights, values.shape[1])[1]


def take_rows(values: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``values[idx]`` as a new C-contiguous array (the resampled particles)."""
    idx = np.asarray(idx).astype(np.int64, copy=False)
    out = np.empty((idx.size, values.shape[1]))
    if not kernels.take_rows(np.ascontiguousarray(values, dtype=float), idx, out):
        raise IndexError(f"particle indices outside 0..{len(values) - 1}")
    return out
