"""The friction brake: a torque that opposes wheel spin and never reverses it.

``T = -u clip(omega / omega_eps, -1, 1)`` for a torque magnitude ``u >= 0``.
The regularisation width ``omega_eps = 1 rad/s`` keeps the stuck-brake mode
(time constant ``I_w omega_eps / u``, 0.4 ms at 3000 N m) slower than a 0.1 ms
RK4 step; a locked wheel creeps at under 0.2 m/s.  Used by the plant and by the
estimator's prediction model alike.
"""

from __future__ import annotations

from ..numerics import as_floats
from ._kernels import OMEGA_EPS, brake_torque_slope_ufunc, brake_torque_ufunc

__all__ = ["OMEGA_EPS", "brake_torque", "brake_torque_slope"]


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
    return brake_torque_ufunc(*as_floats(u, omega))


def brake_torque_slope(u, omega):
    """d(brake_torque)/d(omega) [N m s/rad]: ``u / omega_eps`` inside the band, else 0."""
    return brake_torque_slope_ufunc(*as_floats(u, omega))
