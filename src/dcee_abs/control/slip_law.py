"""The feedback-linearising slip-tracking law shared by the oracle and the baselines.

From eqs. (6) and (9), with ``d = max(V, U_floor)``::

    d kappa/dt = (R domega/dt - (1 + kappa [V >= U_floor]) dV/dt) / d
    I_w domega/dt = -u - R F_x

Asking for ``d kappa/dt = -c (kappa - kappa_ref)`` gives the torque::

    u = -R F_x + (I_w / R) (c d (kappa - kappa_ref) - (1 + kappa [V >= U_floor]) dV/dt)

(Ariyur & Krstic 2003, as used by the paper's CSP baseline with ``c = 500``.)
"""

from __future__ import annotations

from ..road.tyre import U_FLOOR
from ..vehicle.params import VehicleParams

#: Slip-tracking gain of the paper's comparison (Section V-C) [1/s].
C_SLIP = 500.0


def slip_rate(kappa: float, domega: float, V: float, dV: float, R: float,
              u_floor: float = U_FLOOR) -> float:
    """The slip's rate of change ``d kappa/dt`` [1/s] (eq. 9 differentiated, module doc).

    Parameters
    ----------
    kappa : float
        Slip ratio [-] (negative under braking).
    domega : float
        The wheel's angular acceleration [rad/s^2].
    V, dV : float
        Ground speed at the contact patch [m/s] and its time derivative [m/s^2]
        (negative when braking).
    R : float
        Wheel radius [m].
    u_floor : float
        Floor of the slip denominator [m/s].
    """
    transport = 1.0 + kappa if V >= u_floor else 1.0
    return (R * domega - transport * dV) / max(V, u_floor)


def slip_tracking_torque(kappa: float, kappa_ref: float, V: float, dV: float, Fx: float,
                         vehicle: VehicleParams, c: float = C_SLIP,
                         u_floor: float = U_FLOOR) -> float:
    """Brake torque per wheel that makes the slip converge to ``kappa_ref``.

    Parameters
    ----------
    kappa, kappa_ref : float
        Current and wanted slip ratio [-] (negative under braking).
    V : float
        Ground speed at the contact patch [m/s].
    dV : float
        Its time derivative [m/s^2] (negative when braking).
    Fx : float
        Longitudinal tyre force [N] (negative braking).
    vehicle : VehicleParams
        Supplies ``R`` [m] and ``I_w`` [kg m^2].
    c : float
        Convergence rate of the slip error [1/s].
    u_floor : float
        Floor of the slip denominator [m/s].

    Returns
    -------
    float
        Torque ``u`` [N m], not yet clipped to the brake's range.
    """
    d = max(V, u_floor)
    transport = 1.0 + kappa if V >= u_floor else 1.0
    return -vehicle.R * Fx + vehicle.I_w / vehicle.R * (c * d * (kappa - kappa_ref) - transport * dV)
