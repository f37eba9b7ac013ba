"""The 3-DOF double-corner prediction model of eq. (10), vectorised over particles.

States ``x = [U, omega_f, omega_r]``, parameters ``Theta = [B, C, D, E]`` held
constant (eq. 11).  One surface under both axles; front brakes only::

    m dU/dt          = 2 F_xf + 2 F_xr
    I_w domega_f/dt  = -T_b(u, omega_f) - R F_xf
    I_w domega_r/dt  = -R F_xr

with per-wheel forces ``F_x = mu(kappa) F_z`` (eqs. 7-9) and quasi-static load
transfer.  The axle loads depend on the braking force, which depends on the
loads; with ``mu_f, mu_r`` the friction coefficients the total force solves::

    F_X = mu_f (m g lever_f - h F_X) / L + mu_r (m g lever_r + h F_X) / L
    =>  F_X = m g (mu_f lever_f + mu_r lever_r) / (L + h (mu_f - mu_r))

(``lever_f = x_G - b``, ``lever_r = a - x_G``; front axle load
``(m g lever_f - h F_X) / L``, and ``F_X < 0`` braking loads the front; both
written once, in ``vehicle._kernels``).

Integration: the wheel mode is stiff at low speed and for stiff particles
(``B C D`` up to 54): its time constant is
``tau = I_w max(U, U_floor) / (R^2 B C D F_z)``, 1.1 ms at 20 m/s but 0.03 ms at
0.5 m/s, so explicit Euler at 1 ms blows up.  Each sub-step is linearly
implicit in the wheel spins (the tyre force linearised in omega with the
analytic Magic Formula slope; stable for any step where the slope is
positive) and explicit in U.  Past the friction peak the linearisation
overshoots, so each particle takes the sub-steps its own wheel mode needs:
enough for ``h <= r tau_i`` with ``r = step_ratio`` below ``step_ratio_below``
(2 below :data:`STEP_RATIO_BELOW`, 5 m/s, by default) and ``r = 1`` above (at least
``substeps``, at most ``max_substeps``).  (Before version 0.3 the step was
``h <= tau_i`` at every speed, and until 0.9.22 the ratio 2 held only below 1 m/s;
``docs/results/substep.md`` has the one-period error of the wheel speed under each
rule, measured on the filter's own particle clouds, and the closed loop.)  The
compiled code is in :mod:`dcee_abs.estimation._kernels`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..road.tyre import U_FLOOR
from ..vehicle.params import VehicleParams
from . import _kernels as kernels

#: Speed under which the sub-steps may be ``step_ratio`` (2) wheel time constants
#: long [m/s].  Below 5 m/s the wheel mode is so stiff that the filter's prediction
#: took most of the control step (3-8 sub-steps a particle from 3 m/s down).  At
#: ratio 2 the one-period error of the front wheel speed there has a p99 of
#: 0.002 m/s and a worst particle of 0.08 m/s, against the sensor's 0.2 m/s
#: (``docs/results/substep.md``; 1 m/s until 0.9.22).
STEP_RATIO_BELOW = 5.0


def check_substep_settings(step_ratio: float, step_ratio_below: float) -> None:
    """Raise ``ValueError`` naming the bad value of the sub-step settings of
    :class:`DoubleCornerModel` (also called by controllers that build one later)."""
    if not (step_ratio > 0 and math.isfinite(step_ratio)):
        raise ValueError(f"step_ratio={step_ratio!r} must be a positive number")
    if not step_ratio_below >= 0:
        raise ValueError(f"step_ratio_below={step_ratio_below!r} m/s must be >= 0")


@dataclass(frozen=True)
class AxleForces:
    """Per-wheel quantities of the double-corner model, each ``(n,)``.

    Attributes
    ----------
    kappa_f, kappa_r : slip ratios [-]
    Fz_f, Fz_r : normal load on one tyre [N]
    Fx_f, Fx_r : longitudinal force of one tyre [N]
    dFx_f, dFx_r : d(F_x)/d(omega) [N s/rad]
    """

    kappa_f: np.ndarray
    kappa_r: np.ndarray
    Fz_f: np.ndarray
    Fz_r: np.ndarray
    Fx_f: np.ndarray
    Fx_r: np.ndarray
    dFx_f: np.ndarray
    dFx_r: np.ndarray


@dataclass(frozen=True)
class DoubleCornerModel:
    """Transition of the augmented state over one control period.

    The arithmetic is in compiled kernels (:mod:`dcee_abs.estimation._kernels`),
    one loop over particles per sub-step; :meth:`predict`, :meth:`forces`,
    :meth:`braking_force_and_peak` and :meth:`predicted_force_and_peak` share
    one implementation of the axle forces.

    Parameters
    ----------
    vehicle : VehicleParams
        The model's car.
    dt : float
        Control period [s].
    substeps : int
        Fewest linearly implicit sub-steps per period.
    max_substeps : int
        Most sub-steps per period (reached only near standstill).
    u_floor : float
        Floor of the slip denominator [m/s].
    step_ratio : float
        Longest sub-step in units of the particle's wheel time constant ``tau``
        (module doc) below ``step_ratio_below``; above it the sub-step is at most
        ``tau``.  2 by default (``docs/results/substep.md`` has the one-period
        errors of 1 and 2 and why only at low speed).
    step_ratio_below : float
        Speed under which ``step_ratio`` applies [m/s] (default
        :data:`STEP_RATIO_BELOW`, 5).
    """

    vehicle: VehicleParams
    dt: float = 1e-3
    substeps: int = 1
    max_substeps: int = 40
    u_floor: float = U_FLOOR
    step_ratio: float = 2.0
    step_ratio_below: float = STEP_RATIO_BELOW

    def __post_init__(self):
        if self.substeps < 1:
            raise ValueError(f"substeps={self.substeps!r} must be >= 1")
        check_substep_settings(self.step_ratio, self.step_ratio_below)
        v = self.vehicle
        p = np.empty(kernels.N_CONSTANTS)
        p[kernels.K_M], p[kernels.K_G], p[kernels.K_R], p[kernels.K_IW] = v.m, v.g, v.R, v.I_w
        p[kernels.K_LEVER_R], p[kernels.K_LEVER_F] = v.lever_rear, v.lever_front
        p[kernels.K_L], p[kernels.K_H], p[kernels.K_UFLOOR] = v.L, v.h, self.u_floor
        p[kernels.K_DT], p[kernels.K_RATIO] = self.dt, self.step_ratio
        p[kernels.K_RATIO_BELOW] = self.step_ratio_below
        object.__setattr__(self, "_p", p)

    def substep_counts(self, U, B, C, D) -> np.ndarray:
        """Sub-steps each particle takes over one period (module doc); arguments
        ``(n,)``, result ``(n,)`` integers."""
        cols = [np.ascontiguousarray(x, dtype=float).reshape(-1) for x in (U, B, C, D)]
        out = np.empty(cols[0].size, dtype=np.int64)
        kernels.substep_counts(*cols, self._p, self.substeps, self.max_substeps, out)
        return out

    def forces(self, U, omega_f, omega_r, B, C, D, E) -> AxleForces:
        """Tyre forces and loads of each particle (all arguments ``(n,)``)."""
        cols = [np.ascontiguousarray(np.broadcast_to(x, np.shape(U)), dtype=float)
                for x in (U, omega_f, omega_r, B, C, D, E)]
        out = np.empty((8, cols[0].size))
        kernels.forces(*cols, self._p, out)
        return AxleForces(*out)

    def predict(self, values: np.ndarray, u, rng: np.random.Generator | None = None,
                u_rear: float = 0.0) -> np.ndarray:
        """Advance every particle by one period with brake torque ``u`` [N m] per front wheel.

        Parameters
        ----------
        values : ndarray (n, 7)
            Augmented states ``[U, omega_f, omega_r, B, C, D, E]``.
        u : float or ndarray (n,)
            Brake torque magnitude on each front wheel [N m], one for all or one
            per particle.
        rng : numpy.random.Generator, optional
            Unused: this transition is deterministic (the filter's diversity comes
            from regularisation).  Part of the model interface, for models with
            process noise.
        u_rear : float
            Brake torque magnitude on each rear wheel [N m], one for all (0: the
            paper's front-only braking, the rear wheels rolling freely).

        Returns
        -------
        ndarray (n, 7)
            New C-contiguous array; the parameters are copied unchanged (eq. 11).
        """
        values = np.ascontiguousarray(values, dtype=float)
        u_arr = np.ascontiguousarray(u, dtype=float).reshape(-1)
        if u_arr.size != 1 and u_arr.size != values.shape[0]:
            raise ValueError(f"u has {u_arr.size} torques for {values.shape[0]} particles")
        out = np.empty_like(values)
        kernels.predict(values, u_arr, float(u_rear), self._p, self.substeps,
                        self.max_substeps, out)
        return out

    def braking_force_and_peak(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Front braking force and the peak the road offers, per particle [N].

        ``F = -F_xf = -mu(kappa_f; Theta) F_zf`` (positive when braking) and
        ``F* = D F_zf`` (Section IV-B), both for one front tyre.
        """
        values = np.ascontiguousarray(values, dtype=float)
        F, F_star = np.empty(values.shape[0]), np.empty(values.shape[0])
        kernels.force_and_peak(values, self._p, F, F_star)
        return F, F_star

    def predicted_force_and_peak(self, values: np.ndarray, torques, u_rear: float = 0.0,
                                 periods: int = 1, extra: int = 0
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """Front force and peak [N] of each particle ``periods`` periods ahead under each
        torque held.

        What DCEE's dual cost needs (Section IV-B, one period): every particle is
        predicted with every candidate torque (:meth:`predict`), then
        :meth:`braking_force_and_peak` of the predictions, in one compiled call.

        Parameters
        ----------
        values : ndarray (M, 7)
            Particles.
        torques : ndarray (A,)
            Candidate brake torques per front wheel [N m].
        u_rear : float
            Brake torque per rear wheel over the period [N m] (0: front-only).
        periods : int
            Control periods each torque is held for (1: eq. 23's one period).
        extra : int
            Further periods the torque is held, integrated as one interval with the
            model's own sub-step rule (``ceil(interval / tau)`` of the wheel mode)
            instead of period by period: cheaper, for a horizon that only has to
            reach past a brake's lag (0: none).

        Returns
        -------
        F, F_star : ndarray (A, M)
            Predicted force and peak of particle ``m`` under torque ``a``, per
            front tyre [N].
        """
        if int(periods) != periods or periods < 1:
            raise ValueError(f"periods={periods!r} must be an integer >= 1")
        if int(extra) != extra or extra < 0:
            raise ValueError(f"extra={extra!r} must be an integer >= 0")
        values = np.ascontiguousarray(values, dtype=float)
        torques = np.ascontiguousarray(torques, dtype=float).reshape(-1)
        A, M = torques.size, values.shape[0]
        F, F_star = np.empty(A * M), np.empty(A * M)
        kernels.predicted_force_and_peak(values, torques, float(u_rear), self._p, self.substeps,
                                         self.max_substeps, int(periods), F, F_star, int(extra))
        return F.reshape(A, M), F_star.reshape(A, M)
