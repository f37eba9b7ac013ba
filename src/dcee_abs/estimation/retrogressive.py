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

import numpy as np

from . import _kernels as kernels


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
    takes_moments = True        # (the filter hands over the predicted readings' moments)

    def __post_init__(self):
        self._limit = chi2_upper_quantile(self.alpha, 3 * self.window)

    def reset(self) -> None:
        self._nis = deque()
        self._quiet = self.refractory_steps
        self._limit = chi2_upper_quantile(self.alpha, 3 * self.window)

    def fires(self, P: float, *, values: np.ndarray, weights: np.ndarray, y: np.ndarray,
              variance: np.ndarray, moments=None, **_) -> bool:
        """Whether to reset, given the predicted particles ``values`` ``(n, 7)`` (states in
        the first three columns), their weights, the measurement and its noise variances;
        ``moments``: the states' weighted mean ``(3,)`` and covariance ``(3, 3)`` if the
        filter has them already (None: computed here)."""
        nis = (kernels.normalised_innovation(values, weights, y, variance) if moments is None
               else kernels.normalised_innovation_of(moments[0], moments[1], y, variance))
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


TRIGGERS = {cls.name: cls for cls in (PeakForceUncertaintyTrigger, InnovationTrigger)}
