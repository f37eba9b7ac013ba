"""The friction brake: a torque that opposes wheel spin and never reverses it.

``T = -u clip(omega / omega_eps, -1, 1)`` for a torque magnitude ``u >= 0``.
The regularisation width ``omega_eps = 1 rad/s`` keeps the stuck-brake mode
(time constant ``I_w omega_eps / u``, 0.4 ms at 3000 N m) slower than a 0.1 ms
RK4 step; a locked wheel creeps at under 0.2 m/s.  Used by the plant and by the
estimator's prediction model alike.
"""

from __future__ import annotations

from numba import njit, vectorize

from ..numerics import INLINE, UFUNC, as_floats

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
    return _brake_torque_ufunc(*as_floats(u, omega))


def brake_torque_slope(u, omega):
    """d(brake_torque)/d(omega) [N m s/rad]: ``u / omega_eps`` inside the band, else 0."""
    return _brake_torque_slope_ufunc(*as_floats(u, omega))


@njit(**INLINE)
def brake(u: float, omega: float) -> tuple[float, float]:
    """``(brake_torque, brake_torque_slope)`` for scalars, compiled: the one implementation."""
    r = omega / OMEGA_EPS
    torque = u * min(max(r, -1.0), 1.0)
    slope = u / OMEGA_EPS if abs(omega) < OMEGA_EPS else 0.0
    return torque, slope


@vectorize(**UFUNC)
def _brake_torque_ufunc(u, omega):
    return brake(u, omega)[0]


@vectorize(**UFUNC)
def _brake_torque_slope_ufunc(u, omega):
    return brake(u, omega)[1]
