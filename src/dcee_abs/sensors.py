"""Sensors (SPEC 4): noisy body speed and axle wheel speeds every control period.

``y = [U, omega_f, omega_r] + V``, ``V ~ N(0, diag(0.2, 0.5, 0.5))`` (variances,
in m^2/s^2 and rad^2/s^2), as in Section V of the paper.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .paper import SENSOR_NOISE_VARIANCE

from .vehicle.plant import StateIndex

#: Measurement noise variances of [U, omega_f, omega_r] (the paper's values).
PAPER_NOISE_VARIANCE = SENSOR_NOISE_VARIANCE


@dataclass(frozen=True)
class SpeedSensors:
    """Additive Gaussian noise on body speed and front/rear wheel speed.

    Parameters
    ----------
    variance : tuple of 3 floats
        Noise variances of U [m^2/s^2], omega_f and omega_r [rad^2/s^2].
    body_speed : bool
        Whether the car measures its body speed (the paper's does; production
        cars do not, SPEC 12: then every U reading is missing, NaN, and U must
        come from the wheels).
    """

    variance: tuple[float, float, float] = PAPER_NOISE_VARIANCE
    body_speed: bool = True

    def __post_init__(self):
        if len(self.variance) != 3 or not all(v >= 0 for v in self.variance):
            raise ValueError(f"sensor variances {self.variance!r} must be three values >= 0")

    @property
    def covariance(self) -> np.ndarray:
        """Noise covariance matrix (3, 3)."""
        return np.diag(self.variance)

    @staticmethod
    def true_output(state: np.ndarray) -> np.ndarray:
        """Noise-free ``[U, omega_f, omega_r]`` of a plant state (axle means)."""
        s = state
        return np.array([s[StateIndex.U],
                         0.5 * (s[StateIndex.OMEGA_1] + s[StateIndex.OMEGA_2]),
                         0.5 * (s[StateIndex.OMEGA_3] + s[StateIndex.OMEGA_4])])

    def measure(self, state: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One noisy measurement ``[U, omega_f, omega_r]`` [m/s, rad/s, rad/s]."""
        y = self.true_output(state) + rng.standard_normal(3) * np.sqrt(self.variance)
        if not self.body_speed:
            y[0] = np.nan
        return y
