"""Regularisation: Gaussian-kernel jitter of the resampled particles, eqs. (20)-(22).

``chi* = chi + h_opt D_k eps``, ``eps ~ N(0, I)``, ``h_opt = A n^(-1/(n_x+4))``,
``A = (4/(n_x+2))^(1/(n_x+4))`` and ``D_k D_k^T = S_k``, the weighted covariance
(eq. 22).  ``D_k`` must be the *lower* Cholesky factor: with the upper factor
``U`` (``S = U^T U``) the jitter's covariance would be ``U U^T``, not ``S``,
which matters here because the seven components differ in scale by orders of
magnitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _kernels as kernels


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
    if kernels.cholesky(S, D):
        return D
    scale = np.maximum(np.diag(S), 1e-300)
    for ridge in (1e-12, 1e-9, 1e-6, 1e-3):
        if kernels.cholesky(S + np.diag(ridge * scale), D):
            return D
    return np.diag(np.sqrt(scale))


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

    The kernel jitter and the floor jitter (variance ``extra^2`` where the
    kernel's own is below ``floor^2``) are drawn as one Gaussian of covariance
    ``h^2 S + diag(extra^2)``; without floors, ``extra = 0`` and it is the plain
    kernel ``h^2 S``.
    """

    scale: float = 1.0
    floor: tuple[float, ...] | None = None
    relative_floor: tuple[float, ...] | None = None

    def regularise(self, values: np.ndarray, S: np.ndarray,
                   rng: np.random.Generator) -> np.ndarray:
        """Jittered copies of ``values`` ``(n, d)`` with covariance ``(scale h_opt)^2 S``."""
        values = np.ascontiguousarray(values, dtype=float)
        n, d = values.shape
        h = self.scale * bandwidth(n, d)
        absolute, relative = self._floors(d)
        cov = np.empty((d, d))
        kernels.jitter_covariance(values, np.ascontiguousarray(S, dtype=float), h, absolute,
                                  relative, cov)
        return add_correlated_normals(values, lower_factor(cov), rng)

    def _floors(self, d: int) -> tuple[np.ndarray, np.ndarray]:
        absolute = np.zeros(d) if self.floor is None else np.asarray(self.floor, dtype=float)
        relative = (np.zeros(d) if self.relative_floor is None
                    else np.asarray(self.relative_floor, dtype=float))
        if absolute.shape != (d,) or relative.shape != (d,):
            raise ValueError(f"floors {self.floor!r} / {self.relative_floor!r} need {d} entries")
        return absolute, relative


def add_correlated_normals(values: np.ndarray, factor: np.ndarray,
                           rng: np.random.Generator) -> np.ndarray:
    """``values + eps @ factor.T`` with ``eps ~ N(0, I)`` of the shape of ``values``.

    ``eps`` is ``rng.standard_normal(values.shape)``, the same numbers, drawn inside
    the compiled kernel from the same generator (numba's port of numpy's ziggurat;
    about 2.5 times faster than numpy's call for 2000 x 7). The product differs from
    numpy's own only by rounding.
    """
    values = np.ascontiguousarray(values, dtype=float)
    out = np.empty_like(values)
    kernels.add_correlated_normals(values, np.ascontiguousarray(factor, dtype=float), rng,
                                   out)
    return out
