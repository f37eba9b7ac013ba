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


def bandwidth(n: int, n_x: int) -> float:
    """Optimal Gaussian-kernel bandwidth ``h_opt = A n^(-1/(n_x+4))``, eq. (21)."""
    A = (4.0 / (n_x + 2.0)) ** (1.0 / (n_x + 4.0))
    return A * n ** (-1.0 / (n_x + 4.0))


def lower_factor(S: np.ndarray) -> np.ndarray:
    """Lower-triangular ``D`` with ``D D^T = S``, robust to a near-singular ``S``.

    A tiny ridge, relative to each component's own variance, is added when the
    plain factorisation fails (a collapsed component).
    """
    try:
        return np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        scale = np.maximum(np.diag(S), 1e-300)
        for ridge in (1e-12, 1e-9, 1e-6, 1e-3):
            try:
                return np.linalg.cholesky(S + np.diag(ridge * scale))
            except np.linalg.LinAlgError:
                continue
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
        n, d = values.shape
        h = self.scale * bandwidth(n, d)
        if self.floor is None and self.relative_floor is None:
            return values + h * (rng.standard_normal((n, d)) @ lower_factor(S).T)
        # Kernel jitter plus independent floor jitter (variance extra^2 where the
        # kernel's own is below floor^2) is one Gaussian of covariance
        # h^2 S + diag(extra^2): drawn at once, with half the random numbers.
        floor = np.zeros(d) if self.floor is None else np.asarray(self.floor, dtype=float)
        if self.relative_floor is not None:
            floor = np.maximum(floor, np.asarray(self.relative_floor, dtype=float)
                               * np.abs(values.mean(axis=0)))
        if not self.joint_draw:
            jitter = h * (rng.standard_normal((n, d)) @ lower_factor(S).T)
            extra = np.sqrt(np.maximum(floor ** 2 - (h * np.sqrt(np.maximum(np.diag(S), 0.0))) ** 2,
                                       0.0))
            jitter += rng.standard_normal((n, d)) * extra
            return values + jitter
        kernel = h * h * S
        extra2 = np.maximum(floor ** 2 - np.maximum(np.diag(kernel), 0.0), 0.0)
        return values + rng.standard_normal((n, d)) @ lower_factor(kernel + np.diag(extra2)).T
