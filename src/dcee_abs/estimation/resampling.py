"""Resamplers: indices of the particles to keep, each drawn from an explicit generator.

All four are unbiased: particle ``i`` is copied ``n W_i`` times in expectation.
Stratified is the default (the paper's text; Alg. 1 says systematic).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numba import njit

from ..numerics import KERNEL


class Resampler(Protocol):
    """Draws ``m`` indices from normalised weights."""

    def resample(self, weights: np.ndarray, rng: np.random.Generator,
                 m: int | None = None) -> np.ndarray:
        ...


def _search(weights, points):
    """Index of the particle whose share of the cumulative weight holds each point."""
    out = np.empty(len(points), dtype=np.int64)
    _inverse_cdf(np.ascontiguousarray(weights, dtype=float),
                 np.ascontiguousarray(points, dtype=float), out)
    return out


@njit(**KERNEL)
def _inverse_cdf(weights, points, out):
    # The cumulative weights (the last forced to 1), then for each point the first
    # index whose cumulative weight exceeds it (numpy's searchsorted, side="right").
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


class StratifiedResampler:
    """One uniform draw in each of ``m`` equal strata of [0, 1)."""

    name = "stratified"

    def resample(self, weights, rng, m=None):
        m = len(weights) if m is None else m
        out = np.empty(m, dtype=np.int64)
        _stratified(np.ascontiguousarray(weights, dtype=float), rng, out)
        return out


@njit(**KERNEL)
def _stratified(weights, rng, out):
    # The points (j + U_j) / m, drawn in compiled code from the same generator:
    # the same numbers as (np.arange(m) + rng.random(m)) / m.
    m = out.size
    points = np.empty(m)
    for j in range(m):
        points[j] = (j + rng.random()) / m
    _inverse_cdf(weights, points, out)


class SystematicResampler:
    """One uniform offset shared by ``m`` equally spaced points."""

    name = "systematic"

    def resample(self, weights, rng, m=None):
        m = len(weights) if m is None else m
        return _search(weights, (np.arange(m) + rng.random()) / m)


class MultinomialResampler:
    """``m`` independent draws."""

    name = "multinomial"

    def resample(self, weights, rng, m=None):
        m = len(weights) if m is None else m
        return _search(weights, rng.random(m))


class ResidualResampler:
    """``floor(m W_i)`` copies each, the rest by multinomial draws on the residuals."""

    name = "residual"

    def resample(self, weights, rng, m=None):
        m = len(weights) if m is None else m
        counts = np.floor(m * weights).astype(int)
        idx = np.repeat(np.arange(len(weights)), counts)
        rest = m - counts.sum()
        if rest > 0:
            resid = m * weights - counts
            idx = np.concatenate([idx, _search(resid / resid.sum(), rng.random(rest))])
        return idx


RESAMPLERS = {cls.name: cls for cls in (StratifiedResampler, SystematicResampler,
                                         MultinomialResampler, ResidualResampler)}
