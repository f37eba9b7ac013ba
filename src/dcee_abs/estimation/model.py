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
overshoots, so each particle takes the sub-steps its own wheel mode needs:
enough for ``h <= r tau_i`` with ``r = step_ratio`` below ``step_ratio_below``
(2 below 1 m/s by default) and ``r = 1`` above (at least ``substeps``, at most
``max_substeps``).  (Before version 0.2 every particle
took the count of the stiffest one, and before 0.3 the step was ``h <= tau_i``;
``docs/performance.md`` has the one-period error of the wheel speed under each
rule, measured on the filter's own particle clouds.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..numerics import INLINE, KERNEL

from ..road.tyre import U_FLOOR, magic_formula_and_slope, slip_pair
from ..vehicle.brake import brake
from ..vehicle.params import VehicleParams


def check_substep_settings(substep_rule: str, step_ratio: float, step_ratio_below: float) -> None:
    """Raise ``ValueError`` naming the bad value of the sub-step settings of
    :class:`DoubleCornerModel` (also called by controllers that build one later)."""
    if substep_rule not in ("particle", "stiffest"):
        raise ValueError(f"substep_rule {substep_rule!r} must be 'particle' or 'stiffest'")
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

    The arithmetic is in compiled kernels (numba), one loop over particles per
    sub-step; :meth:`predict` and :meth:`forces` share one implementation of the
    axle forces (:func:`axle_forces`).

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
    substep_rule : {"particle", "stiffest"}
        Each particle takes the sub-steps its own wheel mode needs (default), or
        every particle takes the stiffest one's count (version 0.1; slower, see
        ``docs/performance.md``).
    step_ratio : float
        Longest sub-step in units of the particle's wheel time constant ``tau``
        (module doc) below ``step_ratio_below``; above it the sub-step is at most
        ``tau``.  2 by default; 1 is the rule of version 0.2 (``docs/performance.md``
        has the one-period errors of both and why only at low speed).
    step_ratio_below : float
        Speed under which ``step_ratio`` applies [m/s] (default 1).
    """

    vehicle: VehicleParams
    dt: float = 1e-3
    substeps: int = 1
    max_substeps: int = 40
    u_floor: float = U_FLOOR
    substep_rule: str = "particle"
    step_ratio: float = 2.0
    step_ratio_below: float = 1.0

    def __post_init__(self):
        if self.substeps < 1:
            raise ValueError(f"substeps={self.substeps!r} must be >= 1")
        check_substep_settings(self.substep_rule, self.step_ratio, self.step_ratio_below)
        v = self.vehicle
        object.__setattr__(self, "_p", np.array(
            [v.m, v.g, v.R, v.I_w, v.a, -v.b, v.L, v.h, self.u_floor, self.dt, self.step_ratio,
             self.step_ratio_below], dtype=float))

    @property
    def each_particle(self) -> bool:
        """Whether each particle takes its own sub-step count."""
        return self.substep_rule == "particle"

    def substep_counts(self, U, B, C, D) -> np.ndarray:
        """Sub-steps each particle takes over one period under the per-particle rule
        (module doc); arguments ``(n,)``, result ``(n,)`` integers."""
        cols = [np.ascontiguousarray(x, dtype=float).reshape(-1) for x in (U, B, C, D)]
        out = np.empty(cols[0].size, dtype=np.int64)
        _substep_counts(*cols, self._p, self.substeps, self.max_substeps, out)
        return out

    def substeps_for(self, U, B, C, D) -> int:
        """Sub-steps that resolve the stiffest particle's wheel mode (see module doc);
        the most any particle takes."""
        counts = self.substep_counts(U, B, C, D)
        return int(max(counts.max(initial=0), self.substeps))

    def forces(self, U, omega_f, omega_r, B, C, D, E) -> AxleForces:
        """Tyre forces and loads of each particle (all arguments ``(n,)``)."""
        cols = [np.ascontiguousarray(np.broadcast_to(x, np.shape(U)), dtype=float)
                for x in (U, omega_f, omega_r, B, C, D, E)]
        out = np.empty((8, cols[0].size))
        _forces(*cols, self._p, out)
        return AxleForces(*out)

    def predict(self, values: np.ndarray, u, rng: np.random.Generator | None = None) -> np.ndarray:
        """Advance every particle by one period with brake torque ``u`` [N m] per front wheel.

        Parameters
        ----------
        values : ndarray (n, 7)
            Augmented states ``[U, omega_f, omega_r, B, C, D, E]``.
        u : float or ndarray (n,)
            Brake torque magnitude on each front wheel [N m], one for all or one
            per particle (DCEE predicts every candidate torque in one call).
        rng : numpy.random.Generator, optional
            Unused: this transition is deterministic (the filter's diversity comes
            from regularisation).  Part of the model interface, for models with
            process noise.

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
        _predict(values, u_arr, self._p, self.substeps, self.max_substeps, self.each_particle, out)
        return out

    def braking_force_and_peak(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Front braking force and the peak the road offers, per particle [N].

        ``F = -F_xf = -mu(kappa_f; Theta) F_zf`` (positive when braking) and
        ``F* = D F_zf`` (Section IV-B), both for one front tyre.
        """
        values = np.ascontiguousarray(values, dtype=float)
        F, F_star = np.empty(values.shape[0]), np.empty(values.shape[0])
        _force_and_peak(values, self._p, F, F_star)
        return F, F_star


# ---------------------------------------------------------------- kernels
# Packed constants: m, g, R, I_w, a, |b|, L, h, u_floor, dt, step_ratio, step_ratio_below.
_M, _G, _R, _IW, _A, _BABS, _L, _H, _UFLOOR, _DT, _RATIO, _RATIO_BELOW = range(12)


@njit(**INLINE)
def _constants(p):
    """The scalars the kernels need, as a tuple (values, so loops see no aliasing)."""
    return p[_R], p[_UFLOOR], p[_M] * p[_G], p[_BABS], p[_A], p[_L], p[_H], 0.5 / p[_L]


@njit(**INLINE)
def axle_forces(U, wf, wr, B, C, D, E, c):
    """Forces of one particle: ``(kappa_f, kappa_r, Fz_f, Fz_r, Fx_f, Fx_r, dFx_f, dFx_r)``.

    Eqs. (7)-(9) per wheel with the quasi-static loads of the module doc;
    ``dFx`` is d(F_x)/d(omega) at fixed load (the load's own dependence is
    second order).  ``c`` is :func:`_constants` of the packed parameters.
    """
    R, u_floor, mg, b_abs, a, L, h, half_inv_L = c
    kf, kr, d_omega = slip_pair(wf, wr, U, R, u_floor)      # d_omega: d kappa / d omega
    mu_f, s_f = magic_formula_and_slope(kf, B, C, D, E)
    mu_r, s_r = magic_formula_and_slope(kr, B, C, D, E)
    F_X = mg * (mu_f * b_abs + mu_r * a) / (L + h * (mu_f - mu_r))
    Fz_f = max((mg * b_abs - h * F_X) * half_inv_L, 0.0)
    Fz_r = max((mg * a + h * F_X) * half_inv_L, 0.0)
    return kf, kr, Fz_f, Fz_r, mu_f * Fz_f, mu_r * Fz_r, s_f * Fz_f * d_omega, s_r * Fz_r * d_omega


@njit(**INLINE)
def substep_count(U, B, C, D, p, substeps, max_substeps):
    """Sub-steps one particle's wheel mode needs over a period: ``ceil(dt / (r tau))``
    with ``tau = I_w max(U, U_floor) / (R^2 B C D F_z,max)`` (module doc) and ``r``
    the model's ``step_ratio`` below ``step_ratio_below`` (else 1), clipped to
    ``[substeps, max_substeps]``."""
    Fz_max = p[_M] * p[_G] / 2.0     # a front tyre carrying all of its axle's share and more
    ratio = p[_RATIO] if U < p[_RATIO_BELOW] else 1.0
    # dt / (r tau) with one division: dt R^2 B C D F_z,max / (r I_w max(U, U_floor)).
    steps = (p[_DT] * p[_R] * p[_R] * Fz_max * (B * C * D)) / (ratio * p[_IW] * max(U, p[_UFLOOR]))
    need = math.ceil(steps) if steps > 0.0 else 1.0
    return int(min(max(substeps, need), max_substeps))


@njit(**KERNEL)
def _substep_counts(U, B, C, D, p, substeps, max_substeps, out):
    for i in range(U.size):
        out[i] = substep_count(U[i], B[i], C[i], D[i], p, substeps, max_substeps)


@njit(**KERNEL)
def _forces(U, wf, wr, B, C, D, E, p, out):
    c = _constants(p)
    for i in range(U.size):
        r = axle_forces(U[i], wf[i], wr[i], B[i], C[i], D[i], E[i], c)
        for j in range(8):
            out[j, i] = r[j]


@njit(**KERNEL)
def front_force_and_peak(U, wf, wr, B, C, D, E, p, F, F_star):
    """``F = -F_xf`` and ``F* = D F_zf`` of each particle (columns in, columns out)."""
    c = _constants(p)
    for i in range(U.size):
        r = axle_forces(U[i], wf[i], wr[i], B[i], C[i], D[i], E[i], c)
        F[i] = -r[4]
        F_star[i] = D[i] * r[2]


@njit(**INLINE)
def _substep(U, wf, wr, B, C, D, E, u, h, k, R, inv_m, c):
    """One linearly implicit sub-step of length ``h`` (``k = h / I_w``) for one particle."""
    _, _, _, _, Fx_f, Fx_r, dFx_f, dFx_r = axle_forces(U, wf, wr, B, C, D, E, c)
    bt, bs = brake(u, wf)
    # Linearly implicit Euler in the wheel spins.
    gf = -bt - R * Fx_f
    jf = -bs - R * dFx_f
    gr = -R * Fx_r
    jr = -R * dFx_r
    # Implicit only along stable directions (j < 0); explicit past the peak.
    wf = wf + k * gf / max(1.0 - k * jf, 1.0)
    wr = wr + k * gr / max(1.0 - k * jr, 1.0)
    U = U + h * 2.0 * (Fx_f + Fx_r) * inv_m
    return U, wf, wr


@njit(**INLINE)
def _sweep(U, wf, wr, B, C, D, E, u, hs, active, R, inv_Iw, inv_m, c):
    """One sub-step of particles ``0 .. active - 1`` (step ``hs[i]`` each).

    The loop runs over the two halves side by side: one sub-step is a long chain
    of dependent operations, and two independent chains per iteration keep the
    vector units busier (about 10 % faster here; used only for the further
    sub-steps at low speed, because each copy of the loop adds about 10 s to the
    first compilation).
    """
    half = active // 2
    for j in range(half):
        k = j + half
        a0, a1, a2 = _substep(U[j], wf[j], wr[j], B[j], C[j], D[j], E[j], u[j],
                              hs[j], hs[j] * inv_Iw, R, inv_m, c)
        b0, b1, b2 = _substep(U[k], wf[k], wr[k], B[k], C[k], D[k], E[k], u[k],
                              hs[k], hs[k] * inv_Iw, R, inv_m, c)
        U[j], wf[j], wr[j] = a0, a1, a2
        U[k], wf[k], wr[k] = b0, b1, b2
    for j in range(2 * half, active):
        U[j], wf[j], wr[j] = _substep(U[j], wf[j], wr[j], B[j], C[j], D[j], E[j], u[j],
                                      hs[j], hs[j] * inv_Iw, R, inv_m, c)


@njit(**KERNEL)
def advance(U, wf, wr, B, C, D, E, u, p, substeps, max_substeps, each_particle=True):
    """One control period of eq. (10) for every particle, in place on the state columns.

    ``u`` (n,) or (1,): brake torque per front wheel of each particle, or one
    for all [N m].  Each particle takes the sub-steps its own wheel mode needs
    (``h <= step_ratio tau_i``, see the module doc).  The first sub-step is one
    vectorised loop over all particles; the particles that need more are then
    gathered, most sub-steps first, so that each further sub-step is a
    contiguous loop over those still moving.  ``each_particle=False``: every
    particle takes the largest count.
    """
    n = U.size
    if u.size != n:
        u = np.full(n, u[0])
    R, inv_m, I_w, dt = p[_R], 1.0 / p[_M], p[_IW], p[_DT]
    inv_Iw = 1.0 / I_w
    c = _constants(p)
    n_sub = np.empty(n, dtype=np.int64)
    hs = np.empty(n)
    count = np.zeros(max_substeps + 1, dtype=np.int64)
    for i in range(n):
        n_sub[i] = substep_count(U[i], B[i], C[i], D[i], p, substeps, max_substeps)
    if not each_particle:
        n_sub[:] = n_sub.max() if n > 0 else substeps
    for i in range(n):
        hs[i] = dt / n_sub[i]
        count[n_sub[i]] += 1
    for i in range(n):             # first sub-step of every particle: vectorised
        U[i], wf[i], wr[i] = _substep(U[i], wf[i], wr[i], B[i], C[i], D[i], E[i], u[i],
                                      hs[i], hs[i] * inv_Iw, R, inv_m, c)
    more = n - count[1]
    if more == 0:
        return
    # The rest, ordered by decreasing sub-step count (counting sort).
    start = np.zeros(max_substeps + 2, dtype=np.int64)
    pos = 0
    for s in range(max_substeps, 1, -1):
        start[s] = pos
        pos += count[s]
    order = np.empty(more, dtype=np.int64)
    for i in range(n):
        if n_sub[i] > 1:
            order[start[n_sub[i]]] = i
            start[n_sub[i]] += 1
    Us, wfs, wrs, us, hh = np.empty(more), np.empty(more), np.empty(more), np.empty(more), np.empty(more)
    Bs, Cs, Ds, Es = np.empty(more), np.empty(more), np.empty(more), np.empty(more)
    for j in range(more):
        i = order[j]
        Us[j], wfs[j], wrs[j], us[j], hh[j] = U[i], wf[i], wr[i], u[i], hs[i]
        Bs[j], Cs[j], Ds[j], Es[j] = B[i], C[i], D[i], E[i]
    active = more
    for s in range(2, n_sub[order[0]] + 1):
        while active > 0 and n_sub[order[active - 1]] < s:
            active -= 1
        _sweep(Us, wfs, wrs, Bs, Cs, Ds, Es, us, hh, active, R, inv_Iw, inv_m, c)
    for j in range(more):
        i = order[j]
        U[i], wf[i], wr[i] = Us[j], wfs[j], wrs[j]


@njit(**KERNEL)
def columns(values, repeat=1):
    """The seven columns of a particle array, as seven separate contiguous arrays.

    With ``repeat`` > 1 the particles are stacked that many times (block after block).
    """
    n = values.shape[0]
    U, wf, wr = np.empty(n * repeat), np.empty(n * repeat), np.empty(n * repeat)
    B, C, D, E = np.empty(n * repeat), np.empty(n * repeat), np.empty(n * repeat), np.empty(n * repeat)
    for r in range(repeat):
        for i in range(n):
            k = r * n + i
            U[k], wf[k], wr[k] = values[i, 0], values[i, 1], values[i, 2]
            B[k], C[k], D[k], E[k] = values[i, 3], values[i, 4], values[i, 5], values[i, 6]
    return U, wf, wr, B, C, D, E


@njit(**KERNEL)
def _force_and_peak(values, p, F, F_star):
    U, wf, wr, B, C, D, E = columns(values)
    front_force_and_peak(U, wf, wr, B, C, D, E, p, F, F_star)


@njit(**KERNEL)
def _predict(values, u, p, substeps, max_substeps, each_particle, out):
    U, wf, wr, B, C, D, E = columns(values)
    advance(U, wf, wr, B, C, D, E, u, p, substeps, max_substeps, each_particle)
    for i in range(values.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = U[i], wf[i], wr[i]
        out[i, 3], out[i, 4], out[i, 5], out[i, 6] = B[i], C[i], D[i], E[i]
