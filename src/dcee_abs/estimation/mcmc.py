"""The Metropolis-Hastings move step after regularisation (Section III-B).

A proposal ``chi*`` (the regularised particle) replaces ``chi`` with probability
``min(1, pi(chi*) / pi(chi))``; outside the constraint set ``pi`` is zero, so
moves that leave it are rejected.  With a symmetric proposal this kernel leaves
``pi`` invariant.  In the filter ``pi`` is the likelihood of the current
measurement (the regularised kernel already approximates the predictive).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import _kernels as kernels


@dataclass(frozen=True)
class MetropolisHastingsMove:
    """Accept or reject proposals particle by particle."""

    def move(self, values: np.ndarray, proposals: np.ndarray,
             log_target: Callable[[np.ndarray], np.ndarray], rng: np.random.Generator,
             log_target_current: np.ndarray | None = None,
             allowed: Callable[[np.ndarray], np.ndarray] | None = None):
        """One MH step for every particle.

        Parameters
        ----------
        values, proposals : ndarray (n, d)
            Current particles and symmetric proposals.
        log_target : callable
            ``log pi`` of an ``(n, d)`` array, up to a constant.
        rng : numpy.random.Generator
        log_target_current : ndarray (n,), optional
            ``log pi(values)`` if already known.
        allowed : callable, optional
            Mask of proposals inside the constraint set.

        Returns
        -------
        (ndarray (n, d), ndarray (n,) of bool)
            The moved particles and which proposals were accepted.
        """
        values = np.ascontiguousarray(values, dtype=float)
        proposals = np.ascontiguousarray(proposals, dtype=float)
        cur = log_target(values) if log_target_current is None else log_target_current
        new = log_target(proposals)
        u = rng.random(len(values))
        ok = (np.ones(len(values), dtype=np.bool_) if allowed is None
              else np.ascontiguousarray(allowed(proposals), dtype=np.bool_))
        out, accept = np.empty_like(values), np.empty(len(values), dtype=np.bool_)
        kernels.mh_accept(values, proposals, np.ascontiguousarray(cur, dtype=float),
                          np.ascontiguousarray(new, dtype=float), u, ok, out, accept)
        return out, accept
