"""The 7-DOF truth model of Section II: body surge, heave and pitch, four wheel spins.

State vector (see :class:`StateIndex`)::

    [X, Z, phi, U, W, q, omega_1, omega_2, omega_3, omega_4, E_diss]

* ``X``, ``Z``: earth position of the body origin O [m] (Z down, from static
  equilibrium); ``phi``: pitch angle [rad], positive nose up (SAE).
* ``U``, ``W``: velocity of O along the body x and z axes [m/s]; ``q`` pitch rate
  [rad/s].  These are the velocities of eqs. (1)-(3).
* ``omega_j``: wheel spin [rad/s]; 1, 2 front left/right, 3, 4 rear left/right.
* ``E_diss``: energy dissipated so far by tyre slip, brakes and dampers [J],
  integrated with the rest so that the energy balance can be audited.

Modelling decisions (also in ``docs/decisions.md``):

* Eqs. (1)-(3) are the Newton-Euler equations of the body about O, in body axes;
  they are solved together for ``dU/dt, dW/dt, dq/dt``.  The paper's ``I_yy`` is
  taken about the centre of gravity, so eq. (3) uses ``I_O = I_yy + m (x_G^2 +
  z_G^2)`` (parallel axes).
* Position and pitch are integrated exactly from body to earth axes.  In the
  suspension law, eqs. (4)-(5), ``z`` and ``W`` are the heave displacement and
  rate of the body over the road.  That rate is ``W cos(phi) - U sin(phi)``, not
  the body-axis ``W``: at 20 m/s and 2 degrees of dive the two differ by 0.7 m/s,
  and confusing them injects a spurious heave.
* Suspension stiffness and damping are per corner; the wheels are massless
  vertically, so a tyre's normal load is its static share plus its suspension
  force, never negative.  Left and right are loaded alike (no roll).
* Tyre forces act on the body at the contact patches, on the road below the
  corner points ``(x_j, 0)`` of the body frame (``x_j = a`` or ``b``): the
  longitudinal force along the road, the normal load normal to it.  The patch
  stays on the road as the body dives, so the load-transfer moment arm is the
  real height of the centre of gravity.  The slip speed ``V_j`` in eq. (9) is
  the ground speed of the body at the patch; with it the energy balance closes
  exactly.
* Brakes: only the front wheels, ``T_1 = T_2 = -u`` in eq. (6) for a brake
  torque magnitude ``u >= 0`` per wheel; a brake never reverses a wheel
  (:mod:`~dcee_abs.vehicle.brake`).
* No aerodynamic drag, rolling resistance or engine braking: a free-rolling car
  keeps its speed, and all deceleration comes from the front tyres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from ..road.schedule import Road
from ..road.tyre import U_FLOOR, magic_formula, slip_ratio
from .brake import brake_torque
from .params import VehicleParams


class StateIndex(IntEnum):
    """Positions in the plant state vector."""

    X = 0
    Z = 1
    PHI = 2
    U = 3
    W = 4
    Q = 5
    OMEGA_1 = 6
    OMEGA_2 = 7
    OMEGA_3 = 8
    OMEGA_4 = 9
    E_DISS = 10


N_STATES = len(StateIndex)


@dataclass(frozen=True)
class PlantOutputs:
    """What the plant does at one instant, per wheel where it says ``(4,)``.

    Attributes
    ----------
    V : ndarray (4,)
        Ground speed of the body at each contact patch [m/s].
    kappa : ndarray (4,)
        Slip ratio, eq. (9) [-].
    mu : ndarray (4,)
        Friction coefficient, eq. (8) [-].
    Fz : ndarray (4,)
        Tyre normal load [N].
    Fx : ndarray (4,)
        Tyre longitudinal force along the road [N] (negative braking).
    mu_peak : ndarray (4,)
        Peak friction coefficient of the surface under each wheel [-].
    torque : ndarray (4,)
        Brake/drive torque on each wheel, ``T_j`` of eq. (6) [N m].
    dstate : ndarray (11,)
        Time derivative of the state.
    """

    V: np.ndarray
    kappa: np.ndarray
    mu: np.ndarray
    Fz: np.ndarray
    Fx: np.ndarray
    mu_peak: np.ndarray
    torque: np.ndarray
    dstate: np.ndarray


class SevenDofPlant:
    """The 7-DOF braking car on a road, integrated with fixed-step RK4.

    Parameters
    ----------
    vehicle : VehicleParams
        The car (default: the paper's Table 1).
    road : Road
        Surface under each axle in time and distance.
    substep : float, optional
        Largest RK4 step [s]; a control period is split into equal sub-steps no
        longer than this.  Default 1e-4 s: the wheel mode is stiff at low speed.
    u_floor : float, optional
        Floor of the slip denominator [m/s], eq. (9).
    """

    def __init__(self, vehicle: VehicleParams, road: Road, substep: float = 1e-4,
                 u_floor: float = U_FLOOR) -> None:
        if not substep > 0:
            raise ValueError(f"substep={substep!r} s must be > 0")
        self.vehicle = vehicle
        self.road = road
        self.substep = substep
        self.u_floor = u_floor
        v = vehicle
        # Corner x positions and per-corner constants, ordered FL, FR, RL, RR.
        self._x = np.array([v.a, v.a, v.b, v.b])
        self._k = np.array([v.k_f, v.k_f, v.k_r, v.k_r])
        self._c = np.array([v.c_f, v.c_f, v.c_r, v.c_r])
        nf, nr = v.static_axle_loads
        self._N0 = np.array([nf, nf, nr, nr]) / 2.0
        self._corners = tuple(zip(self._x.tolist(), self._N0.tolist(), self._k.tolist(),
                                  self._c.tolist()))
        # Mass matrix of eqs. (1)-(3) in (dU/dt, dW/dt, dq/dt), inverted once.
        I_O = v.I_yy + v.m * (v.x_G ** 2 + v.z_G ** 2)
        M = np.array([[v.m, 0.0, v.m * v.z_G],
                      [0.0, v.m, -v.m * v.x_G],
                      [v.m * v.z_G, -v.m * v.x_G, I_O]])
        self._M_inv = np.linalg.inv(M)
        self._M_inv_rows = tuple(self._M_inv.ravel().tolist())
        self._surface_cache: dict = {}

    # ------------------------------------------------------------------ state
    def initial_state(self, v0: float) -> np.ndarray:
        """Static equilibrium, free rolling at speed ``v0`` [m/s]."""
        s = np.zeros(N_STATES)
        s[StateIndex.U] = v0
        s[StateIndex.OMEGA_1:StateIndex.OMEGA_4 + 1] = v0 / self.vehicle.R
        return s

    def road_positions(self, s: np.ndarray) -> tuple[float, float]:
        """Road coordinates of the front and rear axle [m] (front starts at 0)."""
        return self._road_positions(float(s[StateIndex.X]), float(s[StateIndex.PHI]))

    def _road_positions(self, X: float, phi: float) -> tuple[float, float]:
        v = self.vehicle
        c = math.cos(phi)
        return X + v.a * c - v.a, X + v.b * c - v.a

    def _coefficients(self, t: float, X: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
        front, rear = self.road.surfaces_at(t, *self._road_positions(X, phi))
        key = (id(front), id(rear))     # the cache holds the surfaces, so ids stay unique
        cached = self._surface_cache.get(key)
        if cached is None or cached[2] is not front or cached[3] is not rear:
            coeffs = np.array([front.coefficients, front.coefficients,
                               rear.coefficients, rear.coefficients]).T.copy()
            peaks = np.array([front.peak_friction] * 2 + [rear.peak_friction] * 2)
            cached = self._surface_cache[key] = (coeffs, peaks, front, rear)
        return cached[0], cached[1]

    # ------------------------------------------------------------- dynamics
    def evaluate(self, t: float, s: np.ndarray, u: float) -> PlantOutputs:
        """Forces, slips and the state derivative at time ``t`` [s].

        Parameters
        ----------
        t : float
            Time [s] (selects the surface of a time schedule).
        s : ndarray (11,)
            Plant state.
        u : float
            Brake torque magnitude on each front wheel [N m], ``u >= 0``.
        """
        return PlantOutputs(*self._evaluate(t, s, u))

    def _evaluate(self, t, s, u):
        v = self.vehicle
        X, Z, phi, U, W, q = s[:6].tolist()
        omega = s[6:10]
        cp, sp = math.cos(phi), math.sin(phi)
        R = v.R

        # Earth-frame kinematics of O, of the corner points (x_j, 0) and of the
        # contact patches on the road below them (plain floats: this is the hot path).
        Xdot = U * cp + W * sp
        Zdot = -U * sp + W * cp
        delta, delta_dot, V, Fz = [], [], [], []
        for x, N0, k, c in self._corners:
            d = Z - x * sp                              # suspension deflection
            dd = Zdot - q * cp * x
            delta.append(d)
            delta_dot.append(dd)
            V.append(Xdot - q * d - q * sp * x)         # ground speed of the body at the patch
            # Suspension force, eqs. (4)-(5), on top of the static share.
            Fz.append(max(N0 + k * d + c * dd, 0.0))

        # Tyre forces, eqs. (7)-(9).
        (B, C, D, E), mu_peak = self._coefficients(t, X, phi)
        V_arr = np.array(V)
        kappa = slip_ratio(omega, V_arr, R, self.u_floor)
        mu = magic_formula(kappa, B, C, D, E)
        Fz_arr = np.array(Fz)
        Fx_arr = mu * Fz_arr
        Fx = Fx_arr.tolist()

        # Wheel spin, eq. (6): front brakes only, a brake never reverses a wheel.
        brakes = brake_torque(u, omega[:2])
        torque = np.zeros(4)
        torque[:2] = -brakes
        omega_dot = (torque - R * Fx_arr) * (1.0 / v.I_w)

        # Road forces (along, normal to the road) on the body at the patches, in body
        # axes, and their moment about O.
        mg = v.m * v.g
        sum_Fx = -mg * sp
        sum_Fz = mg * cp
        sum_My = v.z_G * (-mg * sp) - v.x_G * mg * cp
        P_diss = float(np.dot(brakes, omega[:2]))
        omega_l = omega.tolist()
        for j, (x, _, _, c) in enumerate(self._corners):
            fx_b = Fx[j] * cp + Fz[j] * sp
            fz_b = Fx[j] * sp - Fz[j] * cp
            sum_Fx += fx_b
            sum_Fz += fz_b
            rx = x + delta[j] * sp
            rz = -delta[j] * cp
            sum_My += rz * fx_b - rx * fz_b
            # Power dissipated: tyre slip and dampers (brakes added above), all >= 0.
            P_diss += Fx[j] * (R * omega_l[j] - V[j])
            if Fz[j] > 0.0:
                P_diss += c * delta_dot[j] * delta_dot[j]

        # Eqs. (1)-(3): the body-axis Newton-Euler equations about O.
        m, xG, zG = v.m, v.x_G, v.z_G
        r1 = sum_Fx - m * W * q + m * xG * q * q                            # eq. (1)
        r2 = sum_Fz + m * U * q + m * zG * q * q                            # eq. (2)
        r3 = sum_My - m * zG * W * q - m * xG * U * q                       # eq. (3)
        Mi = self._M_inv_rows
        Udot = Mi[0] * r1 + Mi[1] * r2 + Mi[2] * r3
        Wdot = Mi[3] * r1 + Mi[4] * r2 + Mi[5] * r3
        qdot = Mi[6] * r1 + Mi[7] * r2 + Mi[8] * r3

        ds = np.empty(N_STATES)
        ds[:6] = (Xdot, Zdot, q, Udot, Wdot, qdot)
        ds[6:10] = omega_dot
        ds[10] = P_diss
        return V_arr, kappa, mu, Fz_arr, Fx_arr, mu_peak, torque, ds

    def derivative(self, t: float, s: np.ndarray, u: float) -> np.ndarray:
        """Time derivative of the state [per s]."""
        return self._evaluate(t, s, u)[-1]

    def step(self, t: float, s: np.ndarray, u: float, dt: float) -> np.ndarray:
        """Advance the state by ``dt`` [s] with torque ``u`` [N m] held constant.

        Fixed-step RK4 over ``ceil(dt / substep)`` equal sub-steps.
        """
        n = max(1, math.ceil(dt / self.substep - 1e-9))
        h = dt / n
        f = self.derivative
        for i in range(n):
            ti = t + i * h
            k1 = f(ti, s, u)
            k2 = f(ti + 0.5 * h, s + 0.5 * h * k1, u)
            k3 = f(ti + 0.5 * h, s + 0.5 * h * k2, u)
            k4 = f(ti + h, s + h * k3, u)
            s = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return s

    # ------------------------------------------------------------- energy
    def mechanical_energy(self, s: np.ndarray) -> float:
        """Kinetic plus potential energy of the car [J], zero potential at rest.

        Body (about its CG), four wheels, springs (with their static preload)
        and gravity.  With :data:`StateIndex.E_DISS` it closes the energy
        balance: ``mechanical_energy + E_diss`` is constant.
        """
        v = self.vehicle
        X, Z, phi, U, W, q = s[:6]
        omega = s[6:10]
        sp, cp = math.sin(phi), math.cos(phi)
        vGx, vGz = U + q * v.z_G, W - q * v.x_G
        kinetic = 0.5 * v.m * (vGx ** 2 + vGz ** 2) + 0.5 * v.I_yy * q ** 2 \
            + 0.5 * v.I_w * float((omega ** 2).sum())
        delta = Z - self._x * sp
        springs = float((0.5 * self._k * delta ** 2 + self._N0 * delta).sum())
        Z_G = Z - v.x_G * sp + v.z_G * cp
        gravity = -v.m * v.g * (Z_G - v.z_G)
        return kinetic + springs + gravity
