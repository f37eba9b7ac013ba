"""Regularisation: Gaussian-kernel jitter of the resampled particles, eqs. (20)-(22).

``chi* = chi + h_opt D_k eps``, ``eps ~ N(0, I)``, ``h_opt = A n^(-1/(n_x+4))``,
``A = (4/(n_x+2))^(1/(n_x+4))`` and ``D_k D_k^T = S_k``, the weighted covariance
(eq. 22).  ``D_k`` must be the *lower* Cholesky factor: with the upper factor
``U`` (``S = U^T U``) the jitter's covariance would be ``U U^T``, not ``S``,
which matters here because the seven components differ in scale by orders of
magnitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..numerics import KERNEL


def bandwidth(n: int, n_x: int) -> float:
    """Optimal Gaussian-kernel bandwidth ``h_opt = A n^(-1/(n_x+4))``, eq. (21)."""
    A = (4.0 / (n_x + 2.0)) ** (1.0 / (n_x + 4.0))
    return A * n ** (-1.0 / (n_x + 4.0))


def lower_factor(S: np.ndarray) -> np.ndarray:
    """Lower-triangular ``D`` with ``D D^T = S``, robust to a near-singular ``S``.

    A tiny ridge, relative to each component's own variance, is added when the
    plain factorisation fails (a collapsed component).
    """
    S = np.ascontiguousarray(S, dtype=float)
    D = np.empty_like(S)
    if _cholesky(S, D):
        return D
    scale = np.maximum(np.diag(S), 1e-300)
    for ridge in (1e-12, 1e-9, 1e-6, 1e-3):
        if _cholesky(S + np.diag(ridge * scale), D):
            return D
    return np.diag(np.sqrt(scale))


@njit(**KERNEL)
def _cholesky(S, D):
    # Cholesky-Banachiewicz on the lower triangle of S (a few dozen entries: a
    # compiled loop costs less than the call into LAPACK).  False if S is not
    # positive definite (or not finite).
    d = S.shape[0]
    D[:] = 0.0
    for i in range(d):
        for j in range(i + 1):
            acc = S[i, j]
            for k in range(j):
                acc -= D[i, k] * D[j, k]
            if i == j:
                if not acc > 0.0:
                    return False
                D[i, i] = math.sqrt(acc)
            else:
                D[i, j] = acc / D[j, j]
    return True


@dataclass(frozen=True)
class GaussianKernelRegulariser:
    """Proposes jittered particles ``chi + h_opt D eps`` (eq. 20).

    Parameters
    ----------
    scale : float
        Multiplies ``h_opt`` (1 is the paper's).
    floor : tuple of float or None
        Smallest jitter standard deviation per component (after ``h_opt``), in
        the components' units; ``None`` (the paper's) for none.  A floor on the
        tyre parameters ("roughening", Gordon et al. 1993) keeps a collapsed
        particle set able to move.
    relative_floor : tuple of float or None
        A floor in proportion to each component's mean magnitude over the
        resampled particles (e.g. 0.015 on D: 1.5 % of the believed peak);
        the larger of the two floors applies.
    joint_draw : bool
        With a floor: draw the kernel and the floor jitter as one Gaussian
        (default; half the random numbers), or as two (version 0.1).  Same
        distribution, different random streams.
    """

    scale: float = 1.0
    floor: tuple[float, ...] | None = None
    relative_floor: tuple[float, ...] | None = None
    joint_draw: bool = True

    def regularise(self, values: np.ndarray, S: np.ndarray,
                   rng: np.random.Generator) -> np.ndarray:
        """Jittered copies of ``values`` ``(n, d)`` with covariance ``(scale h_opt)^2 S``."""
        values = np.ascontiguousarray(values, dtype=float)
        n, d = values.shape
        h = self.scale * bandwidth(n, d)
        absolute, relative = self._floors(d)
        no_floor = self.floor is None and self.relative_floor is None
        if self.joint_draw or no_floor:
            # Kernel jitter plus independent floor jitter (variance extra^2 where
            # the kernel's own is below floor^2) is one Gaussian of covariance
            # h^2 S + diag(extra^2): drawn at once, with half the random numbers
            # (without floors, extra = 0 and this is the plain kernel h^2 S).
            cov = np.empty((d, d))
            _jitter_covariance(values, np.ascontiguousarray(S, dtype=float), h, absolute,
                               relative, cov)
            return add_correlated_normals(values, lower_factor(cov), rng)
        # Version 0.1: the kernel jitter and the floor jitter drawn separately.
        floor = np.maximum(absolute, relative * np.abs(values.mean(axis=0)))
        jitter = h * (rng.standard_normal((n, d)) @ lower_factor(S).T)
        extra = np.sqrt(np.maximum(floor ** 2 - (h * np.sqrt(np.maximum(np.diag(S), 0.0))) ** 2,
                                   0.0))
        jitter += rng.standard_normal((n, d)) * extra
        return values + jitter

    def _floors(self, d: int) -> tuple[np.ndarray, np.ndarray]:
        absolute = np.zeros(d) if self.floor is None else np.asarray(self.floor, dtype=float)
        relative = (np.zeros(d) if self.relative_floor is None
                    else np.asarray(self.relative_floor, dtype=float))
        if absolute.shape != (d,) or relative.shape != (d,):
            raise ValueError(f"floors {self.floor!r} / {self.relative_floor!r} need {d} entries")
        return absolute, relative


@njit(**KERNEL)
def _jitter_covariance(values, S, h, absolute, relative, out):
    # h^2 S + diag(extra^2), extra^2 = max(floor^2 - h^2 S_jj, 0) and the floor
    # the larger of the absolute one and relative * |mean of the column|.
    n, d = values.shape
    mean = np.zeros(d)
    if relative.any():
        for i in range(n):
            for j in range(d):
                mean[j] += values[i, j]
        mean /= n
    h2 = h * h
    for j in range(d):
        for k in range(d):
            out[j, k] = h2 * S[j, k]
    for j in range(d):
        floor = max(absolute[j], relative[j] * abs(mean[j]))
        out[j, j] += max(floor * floor - max(out[j, j], 0.0), 0.0)


def add_correlated_normals(values: np.ndarray, factor: np.ndarray,
                           rng: np.random.Generator) -> np.ndarray:
    """``values + eps @ factor.T`` with ``eps ~ N(0, I)`` of the shape of ``values``.

    The same normal numbers, in the same order, as ``rng.standard_normal(values.shape)``
    (drawn in compiled code from the same generator, about three times faster
    than numpy's own call); the product differs from numpy's only by rounding.
    """
    values = np.ascontiguousarray(values, dtype=float)
    out = np.empty_like(values)
    _add_correlated_normals(values, np.ascontiguousarray(factor, dtype=float), rng, out)
    return out


@njit(**KERNEL)
def _add_correlated_normals(values, factor, rng, out):
    # Drawn row by row (numpy's order), kept as columns so that each product
    # term is a contiguous loop over the particles (vectorised).
    n, d = values.shape
    eps = np.empty((d, n))
    acc = np.empty((d, n))
    for i in range(n):
        for j in range(d):
            eps[j, i] = rng.standard_normal()
            acc[j, i] = values[i, j]
    for k in range(d):
        a = acc[k]
        for j in range(d):
            f = factor[k, j]
            if f != 0.0:                      # the factor is usually triangular
                e = eps[j]
                for i in range(n):
                    a[i] += f * e[i]
    for i in range(n):
        for k in range(d):
            out[i, k] = acc[k, i]
