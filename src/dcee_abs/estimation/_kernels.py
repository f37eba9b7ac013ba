"""Compiled estimation: the prediction model (eq. 10) and the filter's arithmetic.

Compiled code only; the Python API (:class:`~dcee_abs.estimation.DoubleCornerModel`,
:class:`~dcee_abs.estimation.RegularizedParticleFilter` and its parts) sits in
the modules beside this one and calls these kernels.  Sections:

* particle layout and the model's packed constants (named indices);
* the double-corner model: axle forces, sub-step counts, one period of eq. (10);
* weights and moments: eqs. (17), (18), (22), reweighting, summaries;
* resampling, regularisation (eqs. 20-22, one Cholesky factorisation), the
  Metropolis-Hastings accept, the prior box, the likelihood (eq. 16) and the
  innovation test.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._kernels import exp
from ..numerics import INLINE, KERNEL
from ..road._kernels import magic_formula_and_slope, slip, slip_per_spin
from ..vehicle._kernels import brake, force_with_load_transfer, quasi_static_tyre_loads

# ---------------------------------------------------------------- layouts
#: Columns of a particle array ``[U, omega_f, omega_r, B, C, D, E]``.
I_U, I_WF, I_WR, I_B, I_C, I_D, I_E = range(7)
N_COLUMNS = 7

#: Packed constants of the model (see ``DoubleCornerModel``), in this order:
#: m [kg], g [m/s^2], R [m], I_w [kg m^2], lever_r = a - x_G [m],
#: lever_f = x_G - b [m], L [m], h [m], u_floor [m/s], dt [s], step_ratio [-],
#: step_ratio_below [m/s].
(K_M, K_G, K_R, K_IW, K_LEVER_R, K_LEVER_F, K_L, K_H, K_UFLOOR, K_DT, K_RATIO,
 K_RATIO_BELOW) = range(12)
N_CONSTANTS = 12


# ------------------------------------------------------ double-corner model
@njit(**INLINE)
def model_constants(p):
    """The scalars the model's kernels need, as a tuple (values: loops see no aliasing)."""
    return (p[K_R], p[K_UFLOOR], p[K_M] * p[K_G], p[K_LEVER_F], p[K_LEVER_R], p[K_L], p[K_H],
            0.5 / p[K_L])


@njit(**INLINE)
def axle_forces(U, wf, wr, B, C, D, E, c):
    """Forces of one particle: ``(kappa_f, kappa_r, Fz_f, Fz_r, Fx_f, Fx_r, dFx_f, dFx_r)``.

    Eqs. (7)-(9) per wheel with the quasi-static loads of ``vehicle._kernels``
    (the total force consistent with its own load transfer); ``dFx`` is
    d(F_x)/d(omega) at fixed load (the load's own dependence is second order).
    ``c`` is :func:`model_constants` of the packed parameters.
    """
    R, u_floor, mg, lever_f, lever_r, L, h, half_inv_L = c
    kf = slip(wf, U, R, u_floor)                       # eq. (9), both wheels over U
    kr = slip(wr, U, R, u_floor)
    d_omega = slip_per_spin(U, R, u_floor)             # d kappa / d omega
    mu_f, s_f = magic_formula_and_slope(kf, B, C, D, E)   # eq. (8)
    mu_r, s_r = magic_formula_and_slope(kr, B, C, D, E)
    F_X = force_with_load_transfer(mu_f, mu_r, mg, lever_f, lever_r, L, h)
    Fz_f, Fz_r = quasi_static_tyre_loads(F_X, mg, lever_f, lever_r, h, half_inv_L)
    Fz_f = max(Fz_f, 0.0)
    Fz_r = max(Fz_r, 0.0)
    return kf, kr, Fz_f, Fz_r, mu_f * Fz_f, mu_r * Fz_r, s_f * Fz_f * d_omega, s_r * Fz_r * d_omega


@njit(**INLINE)
def substep_count(U, B, C, D, p, substeps, max_substeps):
    """Sub-steps one particle's wheel mode needs over a period: ``ceil(dt / (r tau))``
    with ``tau = I_w max(U, U_floor) / (R^2 B C D F_z,max)`` and ``r`` the model's
    ``step_ratio`` below ``step_ratio_below`` (else 1), clipped to
    ``[substeps, max_substeps]``."""
    Fz_max = p[K_M] * p[K_G] / 2.0   # a front tyre carrying all of its axle's share and more
    ratio = p[K_RATIO] if U < p[K_RATIO_BELOW] else 1.0
    # dt / (r tau) with one division: dt R^2 B C D F_z,max / (r I_w max(U, U_floor)).
    steps = ((p[K_DT] * p[K_R] * p[K_R] * Fz_max * (B * C * D))
             / (ratio * p[K_IW] * max(U, p[K_UFLOOR])))
    need = math.ceil(steps) if steps > 0.0 else 1.0
    return int(min(max(substeps, need), max_substeps))


@njit(**KERNEL)
def substep_counts(U, B, C, D, p, substeps, max_substeps, out):
    for i in range(U.size):
        out[i] = substep_count(U[i], B[i], C[i], D[i], p, substeps, max_substeps)


@njit(**KERNEL)
def forces(U, wf, wr, B, C, D, E, p, out):
    """:func:`axle_forces` of each particle into ``out`` (8, n)."""
    c = model_constants(p)
    for i in range(U.size):
        r = axle_forces(U[i], wf[i], wr[i], B[i], C[i], D[i], E[i], c)
        for j in range(8):
            out[j, i] = r[j]


@njit(**KERNEL)
def front_force_and_peak(U, wf, wr, B, C, D, E, p, F, F_star):
    """``F = -F_xf`` and ``F* = D F_zf`` of each particle (columns in, columns out)."""
    c = model_constants(p)
    for i in range(U.size):
        r = axle_forces(U[i], wf[i], wr[i], B[i], C[i], D[i], E[i], c)
        F[i] = -r[4]
        F_star[i] = D[i] * r[2]


@njit(**INLINE)
def _substep(U, wf, wr, B, C, D, E, u, ur, h, k, R, inv_m, c):
    """One linearly implicit sub-step of length ``h`` (``k = h / I_w``) for one particle;
    ``u``, ``ur``: brake torques per front and per rear wheel [N m]."""
    _, _, _, _, Fx_f, Fx_r, dFx_f, dFx_r = axle_forces(U, wf, wr, B, C, D, E, c)
    bt, bs = brake(u, wf)
    # Linearly implicit Euler in the wheel spins (eq. 10).
    gf = -bt - R * Fx_f
    jf = -bs - R * dFx_f
    gr = -R * Fx_r
    jr = -R * dFx_r
    if ur != 0.0:                                  # four-wheel braking (SPEC 13)
        bt_r, bs_r = brake(ur, wr)
        gr -= bt_r
        jr -= bs_r
    # Implicit only along stable directions (j < 0); explicit past the peak.
    wf = wf + k * gf / max(1.0 - k * jf, 1.0)
    wr = wr + k * gr / max(1.0 - k * jr, 1.0)
    U = U + h * 2.0 * (Fx_f + Fx_r) * inv_m
    return U, wf, wr


@njit(**INLINE)
def _sweep(U, wf, wr, B, C, D, E, u, ur, hs, active, R, inv_Iw, inv_m, c):
    """One sub-step of particles ``0 .. active - 1`` (step ``hs[i]`` each).

    The loop runs over the two halves side by side: one sub-step is a long chain
    of dependent operations, and two independent chains per iteration keep the
    vector units busier (about 10 % faster here; used only for the further
    sub-steps at low speed, because each copy of the loop adds to the first
    compilation).
    """
    half = active // 2
    for j in range(half):
        k = j + half
        a0, a1, a2 = _substep(U[j], wf[j], wr[j], B[j], C[j], D[j], E[j], u[j], ur,
                              hs[j], hs[j] * inv_Iw, R, inv_m, c)
        b0, b1, b2 = _substep(U[k], wf[k], wr[k], B[k], C[k], D[k], E[k], u[k], ur,
                              hs[k], hs[k] * inv_Iw, R, inv_m, c)
        U[j], wf[j], wr[j] = a0, a1, a2
        U[k], wf[k], wr[k] = b0, b1, b2
    for j in range(2 * half, active):
        U[j], wf[j], wr[j] = _substep(U[j], wf[j], wr[j], B[j], C[j], D[j], E[j], u[j], ur,
                                      hs[j], hs[j] * inv_Iw, R, inv_m, c)


@njit(**KERNEL)
def advance(U, wf, wr, B, C, D, E, u, ur, p, substeps, max_substeps):
    """One control period of eq. (10) for every particle, in place on the state columns.

    ``u`` (n,) or (1,): brake torque per front wheel of each particle, or one
    for all [N m]; ``ur``: per rear wheel, one for all [N m] (0: the paper's
    front-only braking).  Each particle takes the sub-steps its own wheel mode needs
    (:func:`substep_count`).  The first sub-step is one vectorised loop over all
    particles; the particles that need more are then gathered, most sub-steps
    first, so that each further sub-step is a contiguous loop over those still
    moving.
    """
    n = U.size
    if u.size != n:
        u = np.full(n, u[0])
    R, inv_m, I_w, dt = p[K_R], 1.0 / p[K_M], p[K_IW], p[K_DT]
    inv_Iw = 1.0 / I_w
    c = model_constants(p)
    n_sub = np.empty(n, dtype=np.int64)
    hs = np.empty(n)
    count = np.zeros(max_substeps + 1, dtype=np.int64)
    for i in range(n):
        n_sub[i] = substep_count(U[i], B[i], C[i], D[i], p, substeps, max_substeps)
    for i in range(n):
        hs[i] = dt / n_sub[i]
        count[n_sub[i]] += 1
    for i in range(n):             # first sub-step of every particle: vectorised
        U[i], wf[i], wr[i] = _substep(U[i], wf[i], wr[i], B[i], C[i], D[i], E[i], u[i], ur,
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
        _sweep(Us, wfs, wrs, Bs, Cs, Ds, Es, us, ur, hh, active, R, inv_Iw, inv_m, c)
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
            U[k], wf[k], wr[k] = values[i, I_U], values[i, I_WF], values[i, I_WR]
            B[k], C[k], D[k], E[k] = values[i, I_B], values[i, I_C], values[i, I_D], values[i, I_E]
    return U, wf, wr, B, C, D, E


@njit(**KERNEL)
def force_and_peak(values, p, F, F_star):
    """:func:`front_force_and_peak` of a particle array ``(n, 7)``."""
    U, wf, wr, B, C, D, E = columns(values)
    front_force_and_peak(U, wf, wr, B, C, D, E, p, F, F_star)


@njit(**KERNEL)
def predict(values, u, ur, p, substeps, max_substeps, out):
    """One period of eq. (10) for a particle array ``(n, 7)`` into ``out``."""
    U, wf, wr, B, C, D, E = columns(values)
    advance(U, wf, wr, B, C, D, E, u, ur, p, substeps, max_substeps)
    for i in range(values.shape[0]):
        out[i, I_U], out[i, I_WF], out[i, I_WR] = U[i], wf[i], wr[i]
        out[i, I_B], out[i, I_C], out[i, I_D], out[i, I_E] = B[i], C[i], D[i], E[i]


@njit(**KERNEL)
def predicted_force_and_peak(values, u, ur, p, substeps, max_substeps, periods, F, F_star,
                             extra=0):
    """Each of ``M`` particles predicted ``periods`` periods under each of ``A`` front
    torques held (and the rear torque ``ur``), then ``extra`` periods more as one
    interval (its sub-steps by :func:`substep_count`'s rule over the interval, at most
    ``max_substeps`` per period); the front force and peak of each at the end,
    action-major into ``F``, ``F_star`` ``(A M,)``."""
    A, M = u.size, values.shape[0]
    U, wf, wr, B, C, D, E = columns(values, A)        # action-major copies of the M particles
    u_all = np.empty(A * M)
    for a in range(A):
        u_all[a * M:(a + 1) * M] = u[a]
    for _ in range(periods):
        advance(U, wf, wr, B, C, D, E, u_all, ur, p, substeps, max_substeps)
    if extra > 0:
        q = p.copy()
        q[K_DT] = p[K_DT] * extra
        advance(U, wf, wr, B, C, D, E, u_all, ur, q, substeps, max_substeps * extra)
    front_force_and_peak(U, wf, wr, B, C, D, E, p, F, F_star)


@njit(**KERNEL)
def slip_spread(values, weights, R, u_floor):
    """Weighted standard deviation of the front slip (eq. 9) over particles
    ``values`` ``(n, 7)`` of normalised ``weights`` [-]."""
    n = values.shape[0]
    mean = 0.0
    for i in range(n):
        mean += weights[i] * slip(values[i, I_WF], values[i, I_U], R, u_floor)
    var = 0.0
    for i in range(n):
        e = slip(values[i, I_WF], values[i, I_U], R, u_floor) - mean
        var += weights[i] * e * e
    return math.sqrt(max(var, 0.0))


# ------------------------------------------------------- weights, moments
@njit(**KERNEL)
def weighted_mean_into(values, weights, out, first):
    """Eq. (17): ``out[j] += sum_i w_i values[i, first + j]`` for the ``out.size``
    columns from ``first`` (``out`` zeroed by the caller)."""
    # Each column's sum in a register, the rows in order; up to four columns per pass
    # over the rows, so that four independent chains of additions run side by side.
    d = out.size
    j = 0
    while j < d:
        k = min(d - j, 4)
        c = first + j
        if k == 4:
            _sum_four(values, weights, out, c, j)
        elif k == 3:
            _sum_three(values, weights, out, c, j)
        else:
            for q in range(k):
                acc = out[j + q]
                for i in range(values.shape[0]):
                    acc += weights[i] * values[i, c + q]
                out[j + q] = acc
        j += k


@njit(**INLINE)
def _sum_four(values, weights, out, c, j):
    a0, a1, a2, a3 = out[j], out[j + 1], out[j + 2], out[j + 3]
    for i in range(values.shape[0]):
        w = weights[i]
        a0 += w * values[i, c]
        a1 += w * values[i, c + 1]
        a2 += w * values[i, c + 2]
        a3 += w * values[i, c + 3]
    out[j], out[j + 1], out[j + 2], out[j + 3] = a0, a1, a2, a3


@njit(**INLINE)
def _sum_three(values, weights, out, c, j):
    a0, a1, a2 = out[j], out[j + 1], out[j + 2]
    for i in range(values.shape[0]):
        w = weights[i]
        a0 += w * values[i, c]
        a1 += w * values[i, c + 1]
        a2 += w * values[i, c + 2]
    out[j], out[j + 1], out[j + 2] = a0, a1, a2


@njit(**KERNEL)
def weighted_moments(values, weights, mean, var):
    """Weighted mean (eq. 17) and variance ``sum_i w_i (x_i - mean)^2`` per column
    of normalised weights, into ``mean`` and ``var`` ``(d,)``."""
    n, d = values.shape
    mean[:] = 0.0
    weighted_mean_into(values, weights, mean, 0)
    var[:] = 0.0
    for i in range(n):
        for j in range(d):
            e = values[i, j] - mean[j]
            var[j] += weights[i] * e * e


#: Partial sums of :func:`lane_sum_of_products`: a multiple of every vector width.
SUM_LANES = 32


@njit(**INLINE)
def lane_sum_of_products(w, a, b):
    """``sum_i w_i a_i b_i`` as ``SUM_LANES`` partial sums (lane ``l`` takes the rows
    ``i = l mod SUM_LANES`` in order), added in lane order, then the rows left over.

    The order is written here, not left to the compiler: a sum it may reorder
    vectorises to the CPU's vector width and so rounds differently on AVX2 and
    AVX-512 (the same seed then gave another run on another machine,
    ``docs/decisions.md``).  The lanes are an elementwise loop, which vectorises to
    any width without reordering anything.
    """
    n = w.size
    m = n - n % SUM_LANES
    acc = np.zeros(SUM_LANES)
    for i in range(0, m, SUM_LANES):
        wi, ai, bi = w[i:i + SUM_LANES], a[i:i + SUM_LANES], b[i:i + SUM_LANES]
        for lane in range(SUM_LANES):
            acc[lane] += wi[lane] * ai[lane] * bi[lane]
    total = 0.0
    for lane in range(SUM_LANES):
        total += acc[lane]
    for i in range(m, n):
        total += w[i] * a[i] * b[i]
    return total


@njit(**KERNEL)
def weighted_mean_cov(values, weights, d):
    """Weighted mean ``(d,)`` and covariance ``(d, d)`` of eq. (22), of the first ``d``
    columns of ``values``.

    ``S = n/(n-1) (1 / sum w) sum_i w_i (x_i - mu)(x_i - mu)^T``.  The means in
    one pass over the rows (eq. 17, divided by the total weight), then the
    deviations as columns, so that each of the ``d (d + 1) / 2`` sums is a
    contiguous loop, summed in fixed lanes (:func:`lane_sum_of_products`: the same
    rounding on every CPU).  (Leading columns of the whole array rather than a view:
    one compiled version serves the filter's covariance and the innovation test.)
    """
    n = values.shape[0]
    ones = np.ones(n)
    tot = lane_sum_of_products(weights, ones, ones)     # (exact products: the lanes' sum)
    mean = np.zeros(d)
    weighted_mean_into(values, weights, mean, 0)
    mean /= tot
    dev = np.empty((d, n))
    for i in range(n):
        for j in range(d):
            dev[j, i] = values[i, j] - mean[j]
    f = n / (n - 1.0) / tot
    cov = np.empty((d, d))
    for j in range(d):
        a = dev[j]
        for k in range(j + 1):
            cov[j, k] = cov[k, j] = lane_sum_of_products(weights, a, dev[k]) * f
    return mean, cov


@njit(**INLINE)
def effective_sample_size(w):
    """Eq. (18): ``N_eff = 1 / sum w_i^2`` of normalised weights."""
    sq = 0.0
    for i in range(w.size):
        sq += w[i] * w[i]
    return 1.0 / sq


@njit(**KERNEL)
def effective_sample_size_of(w):
    """:func:`effective_sample_size`, callable from Python."""
    return effective_sample_size(w)


@njit(**KERNEL)
def reweight(log_w, loglik, w):
    """Add ``loglik`` to the log-weights, normalise them, and write the weights.

    Non-finite log-likelihoods count as impossible (``-inf``); if every particle
    is impossible the weights go back to uniform.  Returns ``N_eff`` (eq. 18).
    """
    n = log_w.size
    m = -np.inf
    for i in range(n):
        lik = loglik[i]
        log_w[i] += lik if math.isfinite(lik) else -np.inf
    for i in range(n):
        m = max(m, log_w[i])
    if not math.isfinite(m):                         # every particle impossible
        log_w[:] = 0.0
        m = 0.0
    for i in range(n):            # exponentials in a loop of their own: vectorised
        w[i] = exp(log_w[i] - m)
    total = 0.0
    for i in range(n):
        total += w[i]
    lse = m + math.log(total)
    inv = 1.0 / total
    for i in range(n):
        log_w[i] -= lse
        w[i] *= inv
    return effective_sample_size(w)


@njit(**KERNEL)
def summarise(values, w, mean, std, minimum, maximum):
    """Weighted mean and standard deviation, smallest and largest value per column."""
    n, d = values.shape
    var = np.empty(d)
    weighted_moments(values, w, mean, var)
    minimum[:] = np.inf
    maximum[:] = -np.inf
    for i in range(n):
        for j in range(d):
            x = values[i, j]
            minimum[j] = min(minimum[j], x)
            maximum[j] = max(maximum[j], x)
    for j in range(d):
        std[j] = math.sqrt(max(var[j], 0.0))


@njit(**KERNEL)
def take_rows(values, idx, out):
    """``out[i] = values[idx[i]]``; False (and ``out`` partly written) for an index
    outside the array."""
    n = values.shape[0]
    for i in range(idx.size):
        if idx[i] < 0 or idx[i] >= n:
            return False
        for j in range(values.shape[1]):
            out[i, j] = values[idx[i], j]
    return True


# ------------------------------------------------------------- resampling
@njit(**KERNEL)
def inverse_cdf(weights, points, out):
    """For each point in ``[0, 1)`` the particle whose share of the cumulative weight
    holds it (numpy's ``searchsorted(cdf, points, side="right")``, the last
    cumulative weight forced to 1)."""
    n = weights.size
    cdf = np.empty(n)
    acc = 0.0
    for i in range(n):
        acc += weights[i]
        cdf[i] = acc
    cdf[n - 1] = 1.0
    ordered = True
    for j in range(1, points.size):
        if points[j] < points[j - 1]:
            ordered = False
            break
    if ordered:                    # stratified and systematic points: one merge pass
        i = 0
        for j in range(points.size):
            while i < n - 1 and cdf[i] <= points[j]:
                i += 1
            out[j] = i
        return
    for j in range(points.size):
        lo, hi = 0, n
        while lo < hi:
            mid = (lo + hi) // 2
            if cdf[mid] <= points[j]:
                lo = mid + 1
            else:
                hi = mid
        out[j] = min(lo, n - 1)


@njit(**KERNEL)
def stratified(weights, uniforms, out):
    """Stratified resampling into ``out`` (m,): the points ``(j + U_j) / m`` of the
    ``m`` uniforms ``U_j`` in [0, 1).  (The uniforms come from numpy: a generator
    passed into compiled code costs about 12 us per call to type.)"""
    m = out.size
    points = np.empty(m)
    for j in range(m):
        points[j] = (j + uniforms[j]) / m
    inverse_cdf(weights, points, out)


# --------------------------------------------------------- regularisation
@njit(**INLINE)
def cholesky_lower(S, D):
    """Lower-triangular ``D`` with ``D D^T = S`` (Cholesky-Banachiewicz); False if ``S``
    is not positive definite (or not finite).  For the filter's few dozen entries
    a compiled loop costs less than the call into LAPACK."""
    d = S.shape[0]
    D[:] = 0.0
    for i in range(d):
        for j in range(i + 1):
            acc = S[i, j]
            for k in range(j):
                acc -= D[i, k] * D[j, k]
            if i == j:
                if not acc > 0.0:
                    return False
                D[i, i] = math.sqrt(acc)
            else:
                D[i, j] = acc / D[j, j]
    return True


@njit(**KERNEL)
def cholesky(S, D):
    """:func:`cholesky_lower`, callable from Python."""
    return cholesky_lower(S, D)


@njit(**KERNEL)
def jitter_covariance(values, S, h, absolute, relative, out):
    """``h^2 S + diag(extra^2)`` of eq. (20) with floors: ``extra^2 = max(floor^2 -
    h^2 S_jj, 0)``, the floor the larger of ``absolute`` and ``relative`` times
    the column's mean magnitude."""
    n, d = values.shape
    mean = np.zeros(d)
    if relative.any():
        for i in range(n):
            for j in range(d):
                mean[j] += values[i, j]
        mean /= n
    h2 = h * h
    for j in range(d):
        for k in range(d):
            out[j, k] = h2 * S[j, k]
    for j in range(d):
        floor = max(absolute[j], relative[j] * abs(mean[j]))
        out[j, j] += max(floor * floor - max(out[j, j], 0.0), 0.0)


@njit(**KERNEL)
def add_correlated_normals(values, factor, rng, out):
    """``out = values + eps @ factor.T`` with ``eps`` drawn here from the generator
    ``rng`` in the order ``rng.standard_normal(values.shape)`` fills it (row by row):
    the same numbers at a third of numpy's cost. Row by row, so no temporaries
    (the draws, not the products, are the cost)."""
    n, d = values.shape
    eps = np.empty(d)
    for i in range(n):
        for j in range(d):
            eps[j] = rng.standard_normal()
        for k in range(d):
            a = values[i, k]
            for j in range(d):
                a += factor[k, j] * eps[j]
            out[i, k] = a


# ------------------------------------------- move, prior, likelihood, trigger
@njit(**KERNEL)
def mh_accept(values, proposals, cur, new, u, ok, out, accept):
    """Accept where ``u < pi(chi*) / pi(chi) = exp(log pi(chi*) - log pi(chi))`` and the
    proposal is allowed; selects, not branches (the loop vectorises)."""
    n, d = values.shape
    for i in range(n):
        accept[i] = ok[i] & (u[i] < exp(new[i] - cur[i]))
    for i in range(n):
        a = accept[i]
        for j in range(d):
            out[i, j] = proposals[i, j] if a else values[i, j]


@njit(**KERNEL)
def inside_box(values, lo, hi, out):
    """Whether each particle's ``[B, C, D, E]`` lies in ``[lo, hi]``."""
    for i in range(values.shape[0]):
        ok = True
        for j in range(4):
            x = values[i, I_B + j]
            ok = ok & (lo[j] <= x) & (x <= hi[j])        # no short cut: no branches
        out[i] = ok


@njit(**KERNEL)
def keeps_force_sign(B, E):
    """Whether the Magic Formula with ``B, E`` brakes at every slip up to a locked wheel:
    ``(1 - E) B + E atan(B) > 0`` (``prior.force_keeps_sign`` has the derivation)."""
    return (1.0 - E) * B + E * math.atan(B) > 0.0


@njit(**KERNEL)
def force_sign_kept(params, out):
    """:func:`keeps_force_sign` of each row ``[B, C, D, E]`` of ``params``."""
    for i in range(params.shape[0]):
        out[i] = keeps_force_sign(params[i, 0], params[i, 3])


@njit(**KERNEL)
def physical(values, keep_sign, out):
    """Whether each particle's parameters are physical: ``B > 0, 0 < C <= 2, D > 0``;
    with ``keep_sign`` also :func:`keeps_force_sign`."""
    for i in range(values.shape[0]):
        B, C, D, E = values[i, I_B], values[i, I_C], values[i, I_D], values[i, I_E]
        ok = (B > 0.0) & (C > 0.0) & (C <= 2.0) & (D > 0.0)
        if keep_sign and ok:
            ok = keeps_force_sign(B, E)
        out[i] = ok


@njit(**KERNEL)
def gaussian_log_likelihood(states, y, inv_var, out):
    """Eq. (16) up to a constant: ``-1/2 sum_j (x_ij - y_j)^2 / var_j``; a non-finite
    component of ``y`` is left out."""
    w = np.empty(3)
    yy = np.empty(3)
    for j in range(3):
        ok = math.isfinite(y[j])
        w[j] = inv_var[j] if ok else 0.0
        yy[j] = y[j] if ok else 0.0
    for i in range(states.shape[0]):
        acc = 0.0
        for j in range(3):
            r = states[i, j] - yy[j]
            acc += r * r * w[j]
        out[i] = -0.5 * acc


@njit(**KERNEL)
def state_moments(values, weights, mean, cov):
    """Weighted mean ``(3,)`` and covariance ``(3, 3)`` (eq. 22) of the predicted
    states, the first three columns of ``values`` ``(n, 7)``, into ``mean`` and
    ``cov``: what the innovation gate and the retrogressive trigger both read."""
    m, c = weighted_mean_cov(values, weights, 3)
    mean[:] = m
    cov[:, :] = c


@njit(**KERNEL)
def component_innovations(mean, cov, y, variance, z):
    """Each measured component's innovation in standard deviations of its own
    predictive spread: ``z_j = (y_j - E[x_j]) / sqrt(Var[x_j] + variance_j)``, from
    the predicted states' :func:`state_moments`; NaN where ``y_j`` is not finite.
    For the filter's innovation gate."""
    for j in range(3):
        if math.isfinite(y[j]):
            z[j] = (y[j] - mean[j]) / math.sqrt(cov[j, j] + variance[j])
        else:
            z[j] = np.nan


@njit(**KERNEL)
def normalised_innovation(values, weights, y, variance):
    """``nu^T (P_y + R)^-1 nu``, scaled to 3 components, over the finite entries of ``y``.

    ``P_y`` is the weighted covariance (eq. 22) of the predicted states, the first
    three columns of the particles ``values`` ``(n, 7)``; ``R = diag(variance)``,
    ``nu = y - E[x_pred]``; NaN when no entry is finite or the covariance is not
    positive definite.
    """
    mean, full = weighted_mean_cov(values, weights, 3)
    return normalised_innovation_of(mean, full, y, variance)


@njit(**KERNEL)
def normalised_innovation_of(mean, full, y, variance):
    """:func:`normalised_innovation` from the predicted states' :func:`state_moments`."""
    idx = np.empty(3, dtype=np.int64)
    k = 0
    for j in range(3):
        if math.isfinite(y[j]):
            idx[k] = j
            k += 1
    if k == 0:
        return np.nan
    cov, nu = np.empty((k, k)), np.empty(k)
    for a in range(k):
        for b in range(k):
            cov[a, b] = full[idx[a], idx[b]]
        cov[a, a] += variance[idx[a]]
        nu[a] = y[idx[a]] - mean[idx[a]]
    L = np.empty((k, k))
    if not cholesky_lower(cov, L):
        return np.nan
    q = 0.0                     # z = L^-1 nu, and nu^T cov^-1 nu = z^T z
    z = np.empty(k)
    for a in range(k):
        acc = nu[a]
        for c in range(a):
            acc -= L[a, c] * z[c]
        z[a] = acc / L[a, a]
        q += z[a] * z[a]
    return q / k * 3.0


# ------------------------------------------------ toothed-ring readings
@njit(**INLINE)
def _history_at(history, i, head, channel, back):
    """Particle ``i``'s speed ``back`` periods ago (>= 0, fractional: linear between
    the samples at period ends), from its circular ``history`` (newest at ``head``)."""
    K = history.shape[1]
    j = int(back)
    f = back - j
    a = history[i, (head - j) % K, channel]
    if f == 0.0 or j + 1 >= K:
        return a
    return a + f * (history[i, (head - j - 1) % K, channel] - a)


@njit(**KERNEL)
def interval_means(history, head, channel, end_back, length, out):
    """Each particle's mean wheel speed over a window of ``length`` periods that ended
    ``end_back`` periods ago, integrating its sampled speeds as a polygon (the
    reading of a toothed ring is such a mean: one tooth over the time between two
    edges).  ``history`` ``(n, K, 2)`` holds each particle's front and rear speeds
    [rad/s] at the last ``K`` period ends; a window reaching past them is cut there;
    a window of no length is the speed at its end."""
    n, K = history.shape[0], history.shape[1]
    a = min(max(end_back, 0.0), K - 1.0)
    b = min(max(end_back + length, a), K - 1.0)
    for i in range(n):
        if b - a <= 1e-12:
            out[i] = _history_at(history, i, head, channel, a)
            continue
        total = 0.0
        tau = a
        v0 = _history_at(history, i, head, channel, tau)
        while tau < b:
            nxt = min(math.floor(tau) + 1.0, b)
            v1 = _history_at(history, i, head, channel, nxt)
            total += 0.5 * (v0 + v1) * (nxt - tau)
            tau, v0 = nxt, v1
        out[i] = total / (b - a)
