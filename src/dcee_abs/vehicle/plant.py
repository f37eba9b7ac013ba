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
* Brakes: the paper's brakes the front wheels only, ``T_1 = T_2 = -u`` in eq. (6)
  for a brake torque magnitude ``u >= 0`` per wheel; four-wheel braking adds
  ``T_3 = T_4 = -u_rear`` (per axle: left and right alike, as the rest of the
  model).  A brake never reverses a wheel (:mod:`~dcee_abs.vehicle.brake`).
* No aerodynamic drag, rolling resistance or engine braking: a free-rolling car
  keeps its speed, and all deceleration comes from the front tyres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from ..road.schedule import IN_DISTANCE, IN_TIME, Road
from ..road._kernels import ROW_SIZE
from ..road.tyre import U_FLOOR
from . import _kernels as kernels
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
        self._surface_cache: dict = {}
        self._p = pack(v, self._M_inv, self._x, self._N0, self._k, self._c, u_floor)
        table = getattr(road, "table", None)
        self._table = table() if callable(table) else None
        if self._table is not None:
            kind, changes, coefficients = self._table
            if (kind not in (IN_TIME, IN_DISTANCE)
                    or coefficients.shape != (changes.size + 1, ROW_SIZE)):
                raise ValueError(f"road table ({kind!r}, {changes.shape}, {coefficients.shape}) "
                                 f"is not (kind in {IN_TIME}, {IN_DISTANCE}; (k,); "
                                 f"(k + 1, {ROW_SIZE}))")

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

    def _surfaces(self, t: float, X: float, phi: float):
        """The tyre rows (2, ROW_SIZE) of the surfaces under the front and rear axle, and
        the surfaces."""
        front, rear = self.road.surfaces_at(t, *self._road_positions(X, phi))
        key = (id(front), id(rear))     # the cache holds the surfaces, so ids stay unique
        cached = self._surface_cache.get(key)
        if cached is None or cached[1] is not front or cached[2] is not rear:
            rows = np.array([front.tyre_row(), rear.tyre_row()], dtype=float)
            fixed = None
            if not (getattr(front, "load_dependent", False)
                    or getattr(rear, "load_dependent", False)):
                fixed = np.array([front.peak_friction] * 2 + [rear.peak_friction] * 2)
            cached = self._surface_cache[key] = (rows, front, rear, fixed)
        return cached

    @staticmethod
    def _peaks(front, rear, Fz, fixed) -> np.ndarray:
        """Peak friction under each wheel at its load (the same at any load for a
        Magic Formula surface)."""
        if fixed is not None:
            return fixed.copy()
        return np.array([front.peak_friction_at(Fz[0]), front.peak_friction_at(Fz[1]),
                         rear.peak_friction_at(Fz[2]), rear.peak_friction_at(Fz[3])])

    # ------------------------------------------------------------- dynamics
    def evaluate(self, t: float, s: np.ndarray, u: float, u_rear: float = 0.0) -> PlantOutputs:
        """Forces, slips and the state derivative at time ``t`` [s].

        Parameters
        ----------
        t : float
            Time [s] (selects the surface of a time schedule).
        s : ndarray (11,)
            Plant state.
        u : float
            Brake torque magnitude on each front wheel [N m], ``u >= 0``.
        u_rear : float
            The same on each rear wheel [N m] (0: the paper's front-only braking).
        """
        s = np.ascontiguousarray(s, dtype=float)
        rows, front, rear, fixed = self._surfaces(t, float(s[StateIndex.X]),
                                                  float(s[StateIndex.PHI]))
        ds = np.empty(N_STATES)
        aux = np.empty((6, 4))
        kernels.derivative(s, float(u), float(u_rear), rows, 0, 1, self._p, ds, aux)
        V, kappa, mu, Fz, Fx, torque = aux
        return PlantOutputs(V, kappa, mu, Fz, Fx, self._peaks(front, rear, Fz, fixed), torque, ds)

    def derivative(self, t: float, s: np.ndarray, u: float, u_rear: float = 0.0) -> np.ndarray:
        """Time derivative of the state [per s]."""
        return self.evaluate(t, s, u, u_rear).dstate

    def step(self, t: float, s: np.ndarray, u: float, dt: float,
             u_rear: float = 0.0) -> np.ndarray:
        """Advance the state by ``dt`` [s] with torques ``u`` (each front wheel) and
        ``u_rear`` (each rear wheel) [N m] held constant.

        Fixed-step RK4 over ``ceil(dt / substep)`` equal sub-steps, compiled;
        the surface under each axle is looked up at every RK4 stage.
        """
        n = max(1, math.ceil(dt / self.substep - 1e-9))
        s = np.array(s, dtype=float)
        if self._table is not None:
            kind, changes, coefficients = self._table
            return kernels.rk4(s, float(u), float(u_rear), float(t), float(dt), n, self._p,
                               kind, changes, coefficients)
        # A road the kernel cannot read: the same RK4, stage surfaces looked up here.
        h = dt / n
        ds = np.empty((4, N_STATES))
        aux = np.empty((6, 4))
        for i in range(n):
            ti = t + i * h
            for stage, (dt_stage, w) in enumerate(((0.0, 0.0), (0.5, 0.5), (0.5, 0.5),
                                                   (1.0, 1.0))):
                x = s if stage == 0 else s + (w * h) * ds[stage - 1]
                rows = self._surfaces(ti + dt_stage * h, float(x[0]), float(x[2]))[0]
                kernels.derivative(x, float(u), float(u_rear), rows, 0, 1, self._p, ds[stage],
                                   aux)
            s = s + (h / 6.0) * (ds[0] + 2.0 * ds[1] + 2.0 * ds[2] + ds[3])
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


def pack(v: VehicleParams, M_inv, x, N0, k_s, c, u_floor: float) -> np.ndarray:
    """The constants of the compiled derivative in the layout of ``vehicle._kernels``
    (``P_*`` indices): the car, the inverse mass matrix, the four corners."""
    p = np.empty(kernels.P_SIZE)
    p[kernels.P_M], p[kernels.P_G], p[kernels.P_R], p[kernels.P_IW] = v.m, v.g, v.R, v.I_w
    p[kernels.P_XG], p[kernels.P_ZG], p[kernels.P_UFLOOR] = v.x_G, v.z_G, u_floor
    p[kernels.P_MINV:kernels.P_MINV + 9] = np.asarray(M_inv, dtype=float).ravel()
    for start, values in ((kernels.P_CX, x), (kernels.P_CN0, N0), (kernels.P_CK, k_s),
                          (kernels.P_CC, c)):
        p[start:start + 4] = values
    return p
