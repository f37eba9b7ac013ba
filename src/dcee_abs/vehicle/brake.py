"""The friction brake: a torque that opposes wheel spin and never reverses it.

``T = -u clip(omega / omega_eps, -1, 1)`` for a torque magnitude ``u >= 0``.
The regularisation width ``omega_eps = 1 rad/s`` keeps the stuck-brake mode
(time constant ``I_w omega_eps / u``, 0.4 ms at 3000 N m) slower than a 0.1 ms
RK4 step; a locked wheel creeps at under 0.2 m/s.  Used by the plant and by the
estimator's prediction model alike.
"""

from __future__ import annotations

import numpy as np

#: Brake torque regularisation width near zero wheel speed [rad/s].
OMEGA_EPS = 1.0


def brake_torque(u, omega):
    """Magnitude of the torque opposing spin [N m], ``u clip(omega/omega_eps, -1, 1)``.

    Parameters
    ----------
    u : float or ndarray
        Brake torque capacity applied [N m], ``>= 0``.
    omega : float or ndarray
        Wheel spin [rad/s].

    Returns
    -------
    ndarray
        The torque magnitude; the wheel sees ``T = -brake_torque(u, omega)``.
    """
    return np.multiply(u, np.minimum(np.maximum(np.divide(omega, OMEGA_EPS), -1.0), 1.0))


def brake_torque_slope(u, omega):
    """d(brake_torque)/d(omega) [N m s/rad]: ``u / omega_eps`` inside the band, else 0."""
    return np.where(np.abs(omega) < OMEGA_EPS, np.divide(u, OMEGA_EPS), 0.0)
