"""Whether the filter is lost: its best particle far from the measurements for a while.

``N_eff`` alone is not health: a particle set that has collapsed onto a wrong
tyre can keep a healthy ``N_eff`` while every particle misses the data.  The
monitor takes, each step, the largest log-likelihood of the particles (eq. 16,
up to its constant: ``-chi^2 / 2`` over the ``k`` usable components) and turns
it into the best particle's RMS distance from the measurement in standard
deviations, ``best_sigma = sqrt(chi^2_min / k)`` (about 0.6 when the model fits:
the noise of one measurement).  The filter is **lost** while at least
``fraction`` of the last ``window`` steps had ``best_sigma > sigma``.

A test (``tests/unit/test_health.py``) checks DCEE's own filter: not lost on the
paper's dry and wet roads, lost on an ice road below the prior's ``D >= 0.2``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field


@dataclass
class LostMonitor:
    """Declares the filter lost (module doc).

    Parameters
    ----------
    sigma : float
        Distance of the best particle, in measurement standard deviations, that
        counts as far [-].
    window : int
        Steps looked back [-].
    fraction : float
        Share of those steps that must be far [-].
    """

    sigma: float = 1.5
    window: int = 50
    fraction: float = 0.5
    _far: deque = field(default_factory=deque, init=False, repr=False)
    best_sigma: float = field(default=0.0, init=False)
    lost: bool = field(default=False, init=False)

    def __post_init__(self):
        if not (self.sigma > 0 and self.window >= 1 and 0 < self.fraction <= 1):
            raise ValueError(f"sigma {self.sigma!r} > 0, window {self.window!r} >= 1 and "
                             f"fraction {self.fraction!r} in (0, 1] needed")
        self.reset()

    def reset(self) -> None:
        self._far = deque(maxlen=int(self.window))
        self.best_sigma, self.lost = 0.0, False

    def update(self, best_log_likelihood: float, components: int) -> bool:
        """Take this step's largest log-likelihood over ``components`` usable
        measurement components; return whether the filter is lost."""
        if components <= 0 or not math.isfinite(best_log_likelihood):
            return self.lost
        self.best_sigma = math.sqrt(max(-2.0 * best_log_likelihood, 0.0) / components)
        self._far.append(self.best_sigma > self.sigma)
        self.lost = (len(self._far) == self._far.maxlen
                     and sum(self._far) >= self.fraction * len(self._far))
        return self.lost
