"""Resamplers: indices of the particles to keep, each drawn from an explicit generator.

All four are unbiased: particle ``i`` is copied ``n W_i`` times in expectation.
Stratified is the default (the paper's text; Alg. 1 says systematic).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from . import _kernels as kernels


class Resampler(Protocol):
    """Draws ``m`` indices from normalised weights."""

    def resample(self, weights: np.ndarray, rng: np.random.Generator,
                 m: int | None = None) -> np.ndarray:
        ...


def _search(weights, points):
    """Index of the particle whose share of the cumulative weight holds each point."""
    out = np.empty(len(points), dtype=np.int64)
    kernels.inverse_cdf(np.ascontiguousarray(weights, dtype=float),
                        np.ascontiguousarray(points, dtype=float), out)
    return out


class StratifiedResampler:
    """One uniform draw in each of ``m`` equal strata of [0, 1)."""

    name = "stratified"

    def resample(self, weights, rng, m=None):
        m = len(weights) if m is None else m
        out = np.empty(m, dtype=np.int64)
        kernels.stratified(np.ascontiguousarray(weights, dtype=float), rng.random(m), out)
        return out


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
