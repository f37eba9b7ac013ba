"""Retrogressive resampling (Algorithm 2) and its triggers.

At each new measurement, before the update, a trigger looks at the filter; when
it fires, the parameter particles go back to prior draws and the weights to
uniform, while the state particles are kept.  This lets the filter re-learn the
tyre after a step change of the road, which an impoverished particle set cannot.

* :class:`PeakForceUncertaintyTrigger` is the paper's: it fires when the
  uncertainty of the predicted front tyre force tracking error ``P_{k+1|k}``
  reaches its first value ``P_0`` (the uncertainty of the prior).
* :class:`InnovationTrigger` is an addition: it fires when the measurements stop
  agreeing with the predicted ones (a windowed normalised-innovation test).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import math

import numpy as np
from numba import njit

from ..numerics import KERNEL
from .particles import weighted_mean_cov3


@dataclass
class PeakForceUncertaintyTrigger:
    """Alg. 2: fire when ``max P_{k+1|k} >= P_0``, ``P_0`` the first value seen.

    Parameters
    ----------
    refractory_steps : int
        Steps after a reset during which it cannot fire again (0: the paper's).
    """

    refractory_steps: int = 0
    P0: float | None = field(default=None, init=False)
    _quiet: int = field(default=0, init=False)

    name = "peak-force"
    needs_P = True

    def reset(self) -> None:
        self.P0 = None
        self._quiet = 0

    def fires(self, P: float, **_) -> bool:
        """Whether to reset, given the predicted tracking-error variance ``P`` [N^2]."""
        if self.P0 is None:
            self.P0 = P
            return False
        if self._quiet > 0:
            self._quiet -= 1
            return False
        if P >= self.P0:
            self._quiet = self.refractory_steps
            return True
        return False


@dataclass
class InnovationTrigger:
    """Fire when the windowed normalised innovation squared is too large.

    ``NIS_k = nu^T (P_y + R)^-1 nu`` with ``nu = y - E[x_pred]`` and ``P_y`` the
    predicted state covariance; the sum over ``window`` steps is compared with the
    ``1 - alpha`` quantile of chi-square with ``3 window`` degrees of freedom.

    Parameters
    ----------
    window : int
        Steps summed.
    alpha : float
        False-alarm probability per test.
    refractory_steps : int
        Steps after a reset during which it cannot fire.
    """

    window: int = 20
    alpha: float = 1e-4
    refractory_steps: int = 100
    _nis: deque = field(default_factory=deque, init=False)
    _quiet: int = field(default=0, init=False)
    _limit: float = field(default=float("inf"), init=False)

    name = "innovation"
    needs_P = False

    def __post_init__(self):
        self._limit = chi2_upper_quantile(self.alpha, 3 * self.window)

    def reset(self) -> None:
        self._nis = deque()
        self._quiet = self.refractory_steps
        self._limit = chi2_upper_quantile(self.alpha, 3 * self.window)

    def fires(self, P: float, *, states: np.ndarray, weights: np.ndarray, y: np.ndarray,
              variance: np.ndarray, **_) -> bool:
        nis = normalised_innovation(states, weights, y, variance)
        if nis != nis:                      # no usable component
            return False
        self._nis.append(nis)
        if len(self._nis) > self.window:
            self._nis.popleft()
        if self._quiet > 0:
            self._quiet -= 1
            return False
        if len(self._nis) == self.window and sum(self._nis) > self._limit:
            self._nis.clear()
            self._quiet = self.refractory_steps
            return True
        return False


def chi2_upper_quantile(alpha: float, df: int) -> float:
    """The ``1 - alpha`` quantile of chi-square with ``df`` degrees of freedom.

    ``scipy.special.chdtri`` (imported here: ``scipy.stats`` would cost a quarter
    of a second at start-up), called as ``scipy.stats.chi2.ppf`` calls it, so
    the value is the same to the last bit.
    """
    from scipy.special import chdtri
    return float(chdtri(df, 1.0 - (1.0 - alpha)))


@njit(**KERNEL)
def normalised_innovation(states, weights, y, variance):
    """``nu^T (P_y + R)^-1 nu``, scaled to 3 components, over the finite entries of ``y``.

    ``P_y`` is the weighted covariance (eq. 22) of the predicted states ``(n, 3)``,
    ``R = diag(variance)``, ``nu = y - E[x_pred]``; NaN when no entry is finite.
    Solved with a hand-written Cholesky factorisation (at most 3 x 3).
    """
    mean, full = weighted_mean_cov3(states, weights)
    idx = np.empty(3, dtype=np.int64)
    k = 0
    for j in range(3):
        if math.isfinite(y[j]):
            idx[k] = j
            k += 1
    if k == 0:
        return np.nan
    cov, nu = np.empty((k, k)), np.empty(k)
    for a in range(k):
        for b in range(k):
            cov[a, b] = full[idx[a], idx[b]]
        cov[a, a] += variance[idx[a]]
        nu[a] = y[idx[a]] - mean[idx[a]]
    # Cholesky cov = L L^T, then z = L^-1 nu and nu^T cov^-1 nu = z^T z.
    L = np.zeros((k, k))
    for a in range(k):
        for b in range(a + 1):
            acc = cov[a, b]
            for c in range(b):
                acc -= L[a, c] * L[b, c]
            L[a, b] = math.sqrt(acc) if a == b else acc / L[b, b]
    q = 0.0
    z = np.empty(k)
    for a in range(k):
        acc = nu[a]
        for c in range(a):
            acc -= L[a, c] * z[c]
        z[a] = acc / L[a, a]
        q += z[a] * z[a]
    return q / k * 3.0


TRIGGERS = {cls.name: cls for cls in (PeakForceUncertaintyTrigger, InnovationTrigger)}
