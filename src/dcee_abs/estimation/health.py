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


@dataclass
class EdgeMonitor:
    """Declares the belief held at the low-friction prior's stiff, sharp corner.

    Under :data:`~dcee_abs.estimation.prior.LOW_FRICTION_PRIOR` the belief of a sharp
    world curve (C near 2, outside every prior box but the wide one) can settle on
    the corner of its stiff box and stay there for the whole stop: on
    ``28.3172,1.90194,0.541506,-4.19009`` the belief held B 40-48, C 1.56 and D
    0.41-0.45 against the box's C <= 1.601 and D <= 0.45 (0.9.22, by hand,
    ``docs/robustness.md``), while at the held slip the two curves differ by 0.02 of
    friction, so the filter is never lost.  Snow's belief (B 20, C 1.54, D 0.3) is
    inside the first prior's stiffness and below the D line.  The belief is **at
    the edge** once its mean has been stiffer than ``B_min``, sharper than ``C_min``
    and above ``D_min`` for ``steps`` updates in a row.

    Parameters
    ----------
    B_min : float
        Stiffness above which the mean lies outside the first prior's box [-].
    C_min : float
        Shape above which the mean presses the prior's sharpest curves [-].
    D_min : float
        Peak friction above which the mean presses the stiff box's top [-].
    steps : int
        Updates in a row [-] (200: 0.2 s at the 1 ms period).
    """

    B_min: float = 21.0
    C_min: float = 1.5
    D_min: float = 0.40
    steps: int = 200
    held: bool = field(default=False, init=False)
    _run: int = field(default=0, init=False, repr=False)

    def __post_init__(self):
        if not all(math.isfinite(x) for x in (self.B_min, self.C_min, self.D_min)):
            raise ValueError(f"B_min {self.B_min!r}, C_min {self.C_min!r} and D_min "
                             f"{self.D_min!r} must be finite")
        if isinstance(self.steps, bool) or int(self.steps) != self.steps or self.steps < 1:
            raise ValueError(f"steps {self.steps!r} must be an integer >= 1")

    def reset(self) -> None:
        self.held, self._run = False, 0

    def update(self, B: float, C: float, D: float) -> bool:
        """Take this update's posterior mean ``B, C, D`` [-]; return whether the belief
        has been at the edge for ``steps`` updates in a row."""
        at_edge = B > self.B_min and C > self.C_min and D > self.D_min
        self._run = self._run + 1 if at_edge else 0
        self.held = self._run >= self.steps
        return self.held
