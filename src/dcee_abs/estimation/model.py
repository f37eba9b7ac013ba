"""The 3-DOF double-corner prediction model of eq. (10), vectorised over particles.

States ``x = [U, omega_f, omega_r]``, parameters ``Theta = [B, C, D, E]`` held
constant (eq. 11).  One surface under both axles; front brakes only::

    m dU/dt          = 2 F_xf + 2 F_xr
    I_w domega_f/dt  = -T_b(u, omega_f) - R F_xf
    I_w domega_r/dt  = -R F_xr

with per-wheel forces ``F_x = mu(kappa) F_z`` (eqs. 7-9) and quasi-static load
transfer.  The axle loads depend on the braking force, which depends on the
loads; with ``mu_f, mu_r`` the friction coefficients the total force solves::

    F_X = mu_f (m g |b| - h F_X) / L + mu_r (m g a + h F_X) / L
    =>  F_X = m g (mu_f |b| + mu_r a) / (L + h (mu_f - mu_r))

(front axle load ``(m g |b| - h F_X) / L``; ``F_X < 0`` braking loads the front).

Integration: the wheel mode is stiff at low speed and for stiff particles
(``B C D`` up to 54): its time constant is
``tau = I_w max(U, U_floor) / (R^2 B C D F_z)``, 1.1 ms at 20 m/s but 0.03 ms at
0.5 m/s, so explicit Euler at 1 ms blows up.  Each sub-step is linearly
implicit in the wheel spins (the tyre force linearised in omega with the
analytic Magic Formula slope; stable for any step where the slope is
positive) and explicit in U.  Past the friction peak the linearisation
overshoots, so the number of sub-steps follows the stiffest particle: enough
for ``h <= tau_min`` (at least ``substeps``, at most ``max_substeps``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..road.tyre import U_FLOOR, magic_formula, magic_formula_slope
from ..vehicle.brake import brake_torque, brake_torque_slope
from ..vehicle.params import VehicleParams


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
    """

    vehicle: VehicleParams
    dt: float = 1e-3
    substeps: int = 1
    max_substeps: int = 40
    u_floor: float = U_FLOOR

    def __post_init__(self):
        if self.substeps < 1:
            raise ValueError(f"substeps={self.substeps!r} must be >= 1")

    def substeps_for(self, U, B, C, D) -> int:
        """Sub-steps that resolve the stiffest particle's wheel mode (see module doc)."""
        v = self.vehicle
        stiff = float(np.max(B * C * D / np.maximum(U, self.u_floor)))
        Fz_max = v.m * v.g / 2.0        # a front tyre carrying all of its axle's share and more
        tau_min = v.I_w / (v.R ** 2 * stiff * Fz_max)
        return int(min(max(self.substeps, np.ceil(self.dt / tau_min)), self.max_substeps))

    def forces(self, U, omega_f, omega_r, B, C, D, E) -> AxleForces:
        """Tyre forces and loads of each particle (all arguments ``(n,)``)."""
        v = self.vehicle
        d = np.maximum(U, self.u_floor)
        inv_d = 1.0 / d
        kappa_f = (omega_f * v.R - U) * inv_d
        kappa_r = (omega_r * v.R - U) * inv_d
        mu_f = magic_formula(kappa_f, B, C, D, E)
        mu_r = magic_formula(kappa_r, B, C, D, E)
        b_abs, a, L, h, mg = -v.b, v.a, v.L, v.h, v.m * v.g
        F_X = mg * (mu_f * b_abs + mu_r * a) / (L + h * (mu_f - mu_r))
        Fz_f = np.maximum(0.5 * (mg * b_abs - h * F_X) / L, 0.0)
        Fz_r = np.maximum(0.5 * (mg * a + h * F_X) / L, 0.0)
        # d(F_x)/d(omega) at fixed load (the load's own dependence is second order).
        dFx_f = magic_formula_slope(kappa_f, B, C, D, E) * Fz_f * (v.R * inv_d)
        dFx_r = magic_formula_slope(kappa_r, B, C, D, E) * Fz_r * (v.R * inv_d)
        return AxleForces(kappa_f, kappa_r, Fz_f, Fz_r, mu_f * Fz_f, mu_r * Fz_r, dFx_f, dFx_r)

    def predict(self, values: np.ndarray, u: float,
                rng: np.random.Generator | None = None) -> np.ndarray:
        """Advance every particle by one period with brake torque ``u`` [N m] per front wheel.

        Parameters
        ----------
        values : ndarray (n, 7)
            Augmented states ``[U, omega_f, omega_r, B, C, D, E]``.
        u : float
            Brake torque magnitude on each front wheel [N m].
        rng : numpy.random.Generator, optional
            Unused: this transition is deterministic (the filter's diversity comes
            from regularisation).  Part of the model interface, for models with
            process noise.

        Returns
        -------
        ndarray (n, 7)
            New C-contiguous array; the parameters are copied unchanged (eq. 11).
        """
        v = self.vehicle
        out = values.copy()
        U, wf, wr = out[:, 0].copy(), out[:, 1].copy(), out[:, 2].copy()
        B, C, D, E = values[:, 3], values[:, 4], values[:, 5], values[:, 6]
        n_sub = self.substeps_for(U, B, C, D)
        h = self.dt / n_sub
        k = h / v.I_w
        for _ in range(n_sub):
            f = self.forces(U, wf, wr, B, C, D, E)
            # Linearly implicit Euler in the wheel spins.
            gf = -brake_torque(u, wf) - v.R * f.Fx_f
            jf = -brake_torque_slope(u, wf) - v.R * f.dFx_f
            gr = -v.R * f.Fx_r
            jr = -v.R * f.dFx_r
            # Implicit only along stable directions (j < 0); explicit past the peak.
            wf = wf + k * gf / np.maximum(1.0 - k * jf, 1.0)
            wr = wr + k * gr / np.maximum(1.0 - k * jr, 1.0)
            U = U + h * 2.0 * (f.Fx_f + f.Fx_r) / v.m
        out[:, 0], out[:, 1], out[:, 2] = U, wf, wr
        return out

    def braking_force_and_peak(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Front braking force and the peak the road offers, per particle [N].

        ``F = -F_xf = -mu(kappa_f; Theta) F_zf`` (positive when braking) and
        ``F* = D F_zf`` (Section IV-B), both for one front tyre.
        """
        f = self.forces(*values.T)
        return -f.Fx_f, values[:, 5] * f.Fz_f
