"""Compiled vehicle: the brake, quasi-static load transfer and the 7-DOF derivative.

The Python API is in :mod:`~dcee_abs.vehicle.brake`, :mod:`~dcee_abs.vehicle.params`
and :mod:`~dcee_abs.vehicle.plant`; the estimator's model and the controllers'
signal conditioning call the load-transfer functions here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, vectorize

from ..numerics import INLINE, STRICT, UFUNC
from ..road._kernels import slip, tyre_force
from ..road.schedule import IN_TIME

#: Brake torque regularisation width near zero wheel speed [rad/s].
OMEGA_EPS = 1.0

# ------------------------------------------------------------------- brake
@njit(**INLINE)
def brake(u: float, omega: float) -> tuple[float, float]:
    """``(brake_torque, brake_torque_slope)`` for scalars, compiled: the one implementation."""
    r = omega / OMEGA_EPS
    torque = u * min(max(r, -1.0), 1.0)
    slope = u / OMEGA_EPS if abs(omega) < OMEGA_EPS else 0.0
    return torque, slope


@vectorize(**UFUNC)
def brake_torque_ufunc(u, omega):
    return brake(u, omega)[0]


@vectorize(**UFUNC)
def brake_torque_slope_ufunc(u, omega):
    return brake(u, omega)[1]


# ------------------------------------------------------------ hydraulic brake
@njit(**INLINE)
def delayed_command(newer, older, fraction):
    """The command the lag sees over a period [N m]: with a dead time that is not a whole
    number of periods, the period mean of the two held commands it straddles, ``newer``
    and ``older``, ``fraction`` [-] of it on the older."""
    return (1.0 - fraction) * newer + fraction * older


@njit(**INLINE)
def lag_period(x, y, decay, step):
    """``(mean torque over the period, lag state at its end)`` [N m]: the delayed command
    ``x`` held over one period from the lag state ``y``: the exact first-order response
    ``x + (y - x) exp(-dt / tau)`` (``decay``), then the rate limit ``+- step``, the mean the
    trapezoid of the two ends.  The one implementation (``HydraulicBrake.apply`` and
    ``preview``; plain IEEE arithmetic)."""
    change = (x + (y - x) * decay) - y
    if change > step:
        change = step
    elif change < -step:
        change = -step
    y_next = y + change
    return 0.5 * (y + y_next), y_next


@njit(**STRICT)
def hydraulic_preview(commands, y0, older, has_older, periods, fraction, decay, step, out):
    """The hydraulic brake's mean torque [N m] in the ``periods``-th period for each of
    ``commands`` [N m] held from the period they reach the lag, the lag's state then
    ``y0`` [N m], into ``out``; ``older`` is the command the first period's dead-time
    blend straddles if ``has_older`` (else the command itself)."""
    for j in range(commands.size):
        c = commands[j]
        y = y0
        mean = y0
        for k in range(periods):
            x = delayed_command(c, older if (k == 0 and has_older) else c, fraction)
            mean, y = lag_period(x, y, decay, step)
        out[j] = mean


# ------------------------------------------------- quasi-static load transfer
# With F_X the total longitudinal tyre force on the car (negative braking), the
# normal loads of the axles in a steady state are (moments about the contact
# points; lever_f = x_G - b, lever_r = a - x_G, L = a - b)::
#
#     F_z,front axle = (m g lever_f - h F_X) / L,   F_z,rear axle = (m g lever_r + h F_X) / L
#
# used by the estimator's model (eq. 10), the baselines' friction estimate and
# the physical bound (SPEC 8).

@njit(**INLINE)
def quasi_static_tyre_loads(F_X, mg, lever_f, lever_r, h, half_inv_L):
    """Normal load of one front and one rear tyre [N] under total force ``F_X`` [N].

    ``mg`` [N], levers and ``h`` [m], ``half_inv_L = 1 / (2 L)`` [1/m] (module
    comment above).  Not clipped: a load can only be negative past tip-over.
    """
    return (mg * lever_f - h * F_X) * half_inv_L, (mg * lever_r + h * F_X) * half_inv_L


@njit(**INLINE)
def force_with_load_transfer(mu_f, mu_r, mg, lever_f, lever_r, L, h):
    """The total force ``F_X`` [N] that is consistent with its own load transfer.

    Each axle's force is its friction coefficient times its load, and the loads
    depend on ``F_X``: ``F_X = mu_f F_zf(F_X) + mu_r F_zr(F_X)``, so::

        F_X = m g (mu_f lever_f + mu_r lever_r) / (L + h (mu_f - mu_r))
    """
    return mg * (mu_f * lever_f + mu_r * lever_r) / (L + h * (mu_f - mu_r))


# ----------------------------------------------------------- 7-DOF plant
# Packed constants of the compiled derivative, in this order (see plant.pack).
P_M, P_G, P_R, P_IW, P_XG, P_ZG, P_UFLOOR = range(7)
P_MINV = 7            # the inverse mass matrix of eqs. (1)-(3), 9 entries, row-major
P_CX = 16             # per corner (FL, FR, RL, RR): x position [m]
P_CN0 = 20            #   static load [N]
P_CK = 24             #   suspension stiffness [N/m]
P_CC = 28             #   damping [N s/m]
P_SIZE = 32



@njit(**STRICT)
def derivative(s, u, u_rear, table, front, rear, p, ds, aux):
    """State derivative of eqs. (1)-(9) into ``ds``; per-wheel outputs into ``aux``.

    ``u``, ``u_rear``: brake torque magnitudes on each front and each rear wheel [N m].

    ``table[front]``, ``table[rear]``: the tyre rows (``road._kernels.ROW_*``) of the
    surfaces under the front and the rear wheels (FL, FR, RL, RR);
    ``aux`` (6, 4): ground speed at the patch, slip, mu, F_z, F_x, wheel torque.
    """
    Z, phi, U, W, q = s[1], s[2], s[3], s[4], s[5]
    cp, sp = math.cos(phi), math.sin(phi)
    R, m, xG, zG = p[P_R], p[P_M], p[P_XG], p[P_ZG]

    # Earth-frame kinematics of O, of the corner points (x_j, 0) and of the
    # contact patches on the road below them.
    Xdot = U * cp + W * sp
    Zdot = -U * sp + W * cp
    mg = m * p[P_G]
    sum_Fx = -mg * sp
    sum_Fz = mg * cp
    sum_My = zG * (-mg * sp) - xG * mg * cp
    P_diss = 0.0
    for j in range(4):
        x, N0, k, c = p[P_CX + j], p[P_CN0 + j], p[P_CK + j], p[P_CC + j]
        d = Z - x * sp                              # suspension deflection
        dd = Zdot - q * cp * x
        V = Xdot - q * d - q * sp * x               # ground speed of the body at the patch
        Fz = max(N0 + k * d + c * dd, 0.0)          # eqs. (4)-(5) on the static share
        omega = s[6 + j]
        kappa = slip(omega, V, R, p[P_UFLOOR])       # eq. (9)
        mu, Fx = tyre_force(kappa, Fz, table[front] if j < 2 else table[rear])  # eqs. (7)-(8)
        # Wheel spin, eq. (6); a brake never reverses a wheel (the paper brakes the front
        # wheels only: u_rear = 0).
        u_j = u if j < 2 else u_rear
        b = brake(u_j, omega)[0] if u_j != 0.0 else 0.0
        torque = -b
        P_diss += b * omega
        ds[6 + j] = (torque - R * Fx) * (1.0 / p[P_IW])
        # Road forces (along, normal to the road) on the body at the patch, in body
        # axes, and their moment about O.
        fx_b = Fx * cp + Fz * sp
        fz_b = Fx * sp - Fz * cp
        sum_Fx += fx_b
        sum_Fz += fz_b
        rx = x + d * sp
        rz = -d * cp
        sum_My += rz * fx_b - rx * fz_b
        # Power dissipated: tyre slip and dampers (brakes above), all >= 0.
        P_diss += Fx * (R * omega - V)
        if Fz > 0.0:
            P_diss += c * dd * dd
        aux[0, j], aux[1, j], aux[2, j], aux[3, j], aux[4, j], aux[5, j] = \
            V, kappa, mu, Fz, Fx, torque

    # Eqs. (1)-(3): the body-axis Newton-Euler equations about O.
    r1 = sum_Fx - m * W * q + m * xG * q * q                            # eq. (1)
    r2 = sum_Fz + m * U * q + m * zG * q * q                            # eq. (2)
    r3 = sum_My - m * zG * W * q - m * xG * U * q                       # eq. (3)
    ds[0], ds[1], ds[2] = Xdot, Zdot, q
    ds[3] = p[P_MINV + 0] * r1 + p[P_MINV + 1] * r2 + p[P_MINV + 2] * r3
    ds[4] = p[P_MINV + 3] * r1 + p[P_MINV + 4] * r2 + p[P_MINV + 5] * r3
    ds[5] = p[P_MINV + 6] * r1 + p[P_MINV + 7] * r2 + p[P_MINV + 8] * r3
    ds[10] = P_diss


@njit(**STRICT)
def surface_index(q, changes):
    """Which surface of a road table is at ``q`` [s or m]: the changes passed."""
    i = 0
    for c in changes:
        if q >= c:
            i += 1
    return i


@njit(**STRICT)
def stage_surfaces(t, X, phi, p, kind, changes):
    """Rows of a road's table under the front and the rear axle at a stage."""
    if kind == IN_TIME:
        front = rear = surface_index(t, changes)
    else:
        a, b = p[P_CX], p[P_CX + 2]
        c = math.cos(phi)
        front = surface_index(X + a * c - a, changes)
        rear = surface_index(X + b * c - a, changes)
    return front, rear


@njit(**STRICT)
def rk4(s, u, u_rear, t, dt, n, p, kind, changes, table):
    """``n`` RK4 sub-steps over ``dt`` with the road of a road table."""
    h = dt / n
    N = s.size
    k1, k2, k3, k4 = np.empty(N), np.empty(N), np.empty(N), np.empty(N)
    x = np.empty(N)
    aux = np.empty((6, 4))
    for i in range(n):
        ti = t + i * h
        f, r = stage_surfaces(ti, s[0], s[2], p, kind, changes)
        derivative(s, u, u_rear, table, f, r, p, k1, aux)
        for j in range(N):
            x[j] = s[j] + 0.5 * h * k1[j]
        f, r = stage_surfaces(ti + 0.5 * h, x[0], x[2], p, kind, changes)
        derivative(x, u, u_rear, table, f, r, p, k2, aux)
        for j in range(N):
            x[j] = s[j] + 0.5 * h * k2[j]
        f, r = stage_surfaces(ti + 0.5 * h, x[0], x[2], p, kind, changes)
        derivative(x, u, u_rear, table, f, r, p, k3, aux)
        for j in range(N):
            x[j] = s[j] + h * k3[j]
        f, r = stage_surfaces(ti + h, x[0], x[2], p, kind, changes)
        derivative(x, u, u_rear, table, f, r, p, k4, aux)
        w = h / 6.0
        s2 = np.empty(N)
        for j in range(N):
            s2[j] = s[j] + w * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        s = s2
    return s
