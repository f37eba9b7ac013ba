"""Compiled DCEE: the dual terms of eqs. (25)-(27) over the predicted forces.

Compiled code only; :class:`~dcee_abs.control.dcee.DCEEController` calls it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._kernels import exp
from ..numerics import KERNEL


@njit(**KERNEL)
def dual_terms(F, F_star, sigma_f, out):
    """``F_bar``, ``F*_bar`` and ``P`` of each action (eqs. 25-27) into ``out`` (3, A).

    ``F``, ``F_star`` (A, M): predicted force and peak of each drawn particle.
    Hypothesis ``j`` (the force ``F_j`` measured with noise ``sigma_f``)
    reweights particle ``m`` by ``exp(-(F_m - F_j)^2 / 2 sigma_f^2)``; per
    hypothesis the weighted means of ``F`` and ``F*`` and the weighted variance
    of ``F - F*``; ``F_bar``, ``F*_bar`` and ``P`` are their averages over the
    ``M`` hypotheses.
    """
    A, M = F.shape
    w = np.empty((M, M))
    total, F_j, Fs_j, e_j, P_j = np.empty(M), np.empty(M), np.empty(M), np.empty(M), np.empty(M)
    for a in range(A):
        f, fs = F[a], F_star[a]
        total[:] = 0.0
        F_j[:] = 0.0
        Fs_j[:] = 0.0
        P_j[:] = 0.0
        # The kernel is symmetric in (m, j): half of it, then the mirror image.
        for m in range(M):
            for j in range(m + 1):
                d = (f[m] - f[j]) / sigma_f
                w[m, j] = exp(-0.5 * d * d)
        for m in range(M):
            for j in range(m + 1, M):
                w[m, j] = w[j, m]
        # Inner loops run over the hypotheses j and accumulate per j: vectorised.
        for m in range(M):
            for j in range(M):
                total[j] += w[m, j]
                F_j[j] += w[m, j] * f[m]
                Fs_j[j] += w[m, j] * fs[m]
        for j in range(M):
            F_j[j] /= total[j]
            Fs_j[j] /= total[j]
            e_j[j] = F_j[j] - Fs_j[j]
        for m in range(M):
            e_m = f[m] - fs[m]
            for j in range(M):
                e = e_m - e_j[j]
                P_j[j] += w[m, j] * e * e
        sum_F = sum_Fs = sum_P = 0.0
        for j in range(M):
            sum_F += F_j[j]
            sum_Fs += Fs_j[j]
            sum_P += P_j[j] / total[j]
        out[0, a] = sum_F / M
        out[1, a] = sum_Fs / M
        out[2, a] = sum_P / M
