"""The particle set: an ``(n, 7)`` array of augmented states and their log-weights.

Each row is ``chi = [U, omega_f, omega_r, B, C, D, E]`` (Section III): body speed
[m/s], front and rear wheel spin [rad/s] and the four Magic Formula coefficients
[-].  The particle axis is first and the array is kept C-contiguous.
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np
from numba import njit

from ..numerics import KERNEL, SUMS, exp

#: Names of the columns of a particle array.
FIELDS = ("U", "omega_f", "omega_r", "B", "C", "D", "E")
#: Column of each field.
COL = {name: i for i, name in enumerate(FIELDS)}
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
    return float(1.0 / np.dot(weights, weights))


def weighted_mean(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``sum_i W_i chi_i`` of normalised weights, eq. (17), per column ``(d,)``.

    Compiled, so that the filter's step never calls into BLAS (whose thread pool
    wakes up for a matrix-vector product of this size, at a cost of several
    microseconds, and fights for the cores when runs go in parallel).
    """
    values = np.ascontiguousarray(values, dtype=float)
    out = np.zeros(values.shape[1])
    _weighted_mean(values, np.ascontiguousarray(weights, dtype=float), out)
    return out


@njit(**KERNEL)
def _weighted_mean(values, weights, out):
    n, d = values.shape
    for i in range(n):
        for j in range(d):
            out[j] += weights[i] * values[i, j]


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
    return weighted_mean_cov(values, weights)[1]


@njit(**SUMS)
def weighted_mean_cov(values, weights):
    """Weighted mean ``(d,)`` and covariance ``(d, d)`` of eq. (22), compiled.

    The means in one pass over the rows (:func:`weighted_mean`'s kernel, divided
    by the total weight), then the deviations as columns, so that
    each of the ``d (d + 1) / 2`` sums is a contiguous loop the compiler
    vectorises (the sums may be reordered: rounding only).
    """
    n, d = values.shape
    tot = 0.0
    for i in range(n):
        tot += weights[i]
    mean = np.zeros(d)
    _weighted_mean(values, weights, mean)
    mean /= tot
    dev = np.empty((d, n))
    for i in range(n):
        for j in range(d):
            dev[j, i] = values[i, j] - mean[j]
    f = n / (n - 1.0) / tot
    cov = np.empty((d, d))
    for j in range(d):
        a = dev[j]
        for k in range(j + 1):
            b = dev[k]
            acc = 0.0
            for i in range(n):
                acc += weights[i] * a[i] * b[i]
            cov[j, k] = cov[k, j] = acc * f
    return mean, cov


@njit(**KERNEL)
def weighted_mean_cov3(states, weights):
    """Weighted mean ``(3,)`` and covariance ``(3, 3)`` of eq. (22) for three columns.

    The compiled form of :func:`weighted_covariance` for the vehicle states, with
    the sums kept in registers (the innovation test calls it every step).
    """
    n = states.shape[0]
    tot = s0 = s1 = s2 = 0.0
    for i in range(n):
        wi = weights[i]
        tot += wi
        s0 += wi * states[i, 0]
        s1 += wi * states[i, 1]
        s2 += wi * states[i, 2]
    m0, m1, m2 = s0 / tot, s1 / tot, s2 / tot
    c00 = c01 = c02 = c11 = c12 = c22 = 0.0
    for i in range(n):
        wi = weights[i]
        d0, d1, d2 = states[i, 0] - m0, states[i, 1] - m1, states[i, 2] - m2
        c00 += wi * d0 * d0
        c01 += wi * d0 * d1
        c02 += wi * d0 * d2
        c11 += wi * d1 * d1
        c12 += wi * d1 * d2
        c22 += wi * d2 * d2
    f = n / (n - 1.0) / tot
    mean = np.array([m0, m1, m2])
    cov = np.array([[c00, c01, c02], [c01, c11, c12], [c02, c12, c22]]) * f
    return mean, cov


def take_rows(values: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``values[idx]`` as a new C-contiguous array (the resampled particles)."""
    idx = np.asarray(idx).astype(np.int64, copy=False)
    out = np.empty((idx.size, values.shape[1]))
    if not _take_rows(np.ascontiguousarray(values, dtype=float), idx, out):
        raise IndexError(f"particle indices outside 0..{len(values) - 1}")
    return out


@njit(**KERNEL)
def _take_rows(values, idx, out):
    n = values.shape[0]
    for i in range(idx.size):
        if idx[i] < 0 or idx[i] >= n:
            return False
        for j in range(values.shape[1]):
            out[i, j] = values[idx[i], j]
    return True


@njit(**KERNEL)
def reweight(log_w, loglik, w):
    """Add ``loglik`` to the log-weights, normalise them, and write the weights.

    Non-finite log-likelihoods count as impossible (``-inf``); if every particle
    is impossible the weights go back to uniform.  Returns ``N_eff`` (eq. 18).
    """
    n = log_w.size
    m = -np.inf
    for i in range(n):
        lik = loglik[i]
        log_w[i] += lik if math.isfinite(lik) else -np.inf
    for i in range(n):
        m = max(m, log_w[i])
    if not math.isfinite(m):                         # every particle impossible
        log_w[:] = 0.0
        m = 0.0
    for i in range(n):            # exponentials in a loop of their own: vectorised
        w[i] = exp(log_w[i] - m)
    total = 0.0
    for i in range(n):
        total += w[i]
    lse = m + math.log(total)
    inv = 1.0 / total
    for i in range(n):
        log_w[i] -= lse
        w[i] *= inv
    sq = 0.0
    for i in range(n):
        sq += w[i] * w[i]
    return 1.0 / sq


@njit(**KERNEL)
def summarise(values, w, mean, std, minimum, maximum):
    """Weighted mean and standard deviation, smallest and largest value per column."""
    n, d = values.shape
    mean[:] = 0.0
    minimum[:] = np.inf
    maximum[:] = -np.inf
    for i in range(n):
        for j in range(d):
            x = values[i, j]
            mean[j] += w[i] * x
            minimum[j] = min(minimum[j], x)
            maximum[j] = max(maximum[j], x)
    var = np.zeros(d)
    for i in range(n):
        for j in range(d):
            e = values[i, j] - mean[j]
            var[j] += w[i] * e * e
    for j in range(d):
        std[j] = math.sqrt(max(var[j], 0.0))
