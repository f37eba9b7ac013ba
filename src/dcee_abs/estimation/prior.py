"""The prior of Section V and the physical set of the tyre parameters.

States: ``U ~ U[y0_U - 2, y0_U + 2]`` m/s, ``omega ~ U[y0_omega - 3.5, + 3.5]``
rad/s, around the first measurement.  Parameters: ``B ~ U[4, 21]``,
``C ~ U[1.2601, 1.601]``, ``D ~ U[0.2, 1.6]``, ``E ~ U[-12, 2]``.

Note the paper's range for E reaches 2, beyond the physical set ``E <= 1`` that
surfaces obey (:mod:`dcee_abs.road.surfaces`); particles drawn there stay in
the filter (they are simply unlikely), but moves are only accepted inside the
physical set ``B > 0, 0 < C <= 2, D > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..paper import PRIOR_RANGES, PRIOR_STATE_HALFWIDTH
from . import _kernels as kernels
from .particles import N_X


@dataclass(frozen=True)
class UniformPrior:
    """Independent uniform prior on the augmented state.

    Parameters
    ----------
    state_halfwidth : tuple of 3 floats
        Half-width around the first measurement of U [m/s], omega_f, omega_r [rad/s].
    B, C, D, E : tuple (low, high)
        Ranges of the Magic Formula coefficients [-].
    """

    state_halfwidth: tuple[float, float, float] = PRIOR_STATE_HALFWIDTH
    B: tuple[float, float] = PRIOR_RANGES["B"]
    C: tuple[float, float] = PRIOR_RANGES["C"]
    D: tuple[float, float] = PRIOR_RANGES["D"]
    E: tuple[float, float] = PRIOR_RANGES["E"]

    def sample_params(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 4)`` draws of ``[B, C, D, E]``."""
        lo, hi = self._box
        return lo + (hi - lo) * rng.random((n, 4))

    def contains(self, values: np.ndarray) -> np.ndarray:
        """Mask of particles whose parameters lie inside the prior's support."""
        lo, hi = self._box
        out = np.empty(len(values), dtype=np.bool_)
        kernels.inside_box(np.asarray(values, dtype=float), lo, hi, out)
        return out

    @cached_property
    def _box(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.array([self.B[0], self.C[0], self.D[0], self.E[0]]),
                np.array([self.B[1], self.C[1], self.D[1], self.E[1]]))

    def sample(self, y0: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 7)`` particles around the first measurement ``y0`` = [U, omega_f, omega_r]."""
        out = np.empty((n, N_X))
        half = np.asarray(self.state_halfwidth)
        out[:, :3] = y0 + half * (2.0 * rng.random((n, 3)) - 1.0)
        out[:, 3:] = self.sample_params(n, rng)
        return out


#: A box around SPEC 11's world (B 4-30, C 1.0-2.0, D 0.05-1.4, E -15-1), with
#: the paper's upper ends of D and E: the filter's second prior when it finds
#: itself lost (:class:`~dcee_abs.estimation.RegularizedParticleFilter`'s
#: ``wide_prior``).
WORLD_PRIOR = UniformPrior(B=(4.0, 30.0), C=(1.0, 2.0), D=(0.05, 1.6), E=(-15.0, 2.0))
#: The same box with SPEC 11's upper end of E (1, the Magic Formula's physical set):
#: the wide prior of the studies' label ``dcee+wide-e1`` (0.9.17, opt-in;
#: ``docs/robustness.md``).
WORLD_PRIOR_E1 = UniformPrior(B=WORLD_PRIOR.B, C=WORLD_PRIOR.C, D=WORLD_PRIOR.D, E=(-15.0, 1.0))


@dataclass(frozen=True)
class MixturePrior:
    """A mixture of uniform priors: most particles where the paper looks, some where the
    world is.

    Each parameter particle is drawn from ``parts[i]`` with probability
    ``weights[i]``; the states around the first measurement as the first
    part's.  Its density is ``sum_i w_i 1[x in box_i] / V_i`` (``V_i`` the
    volume of box i), which the filter's moves take into their acceptance
    (:meth:`log_density`): a move out of the dense paper box into the sparse
    world one is accepted only as often as the data pay for it.  The support is
    the union of the boxes.

    Parameters
    ----------
    parts : tuple of UniformPrior
        The boxes [-] (the first one's ``state_halfwidth`` is used).
    weights : tuple of float
        Their probabilities (positive, summing to 1) [-].
    """

    parts: tuple[UniformPrior, ...]
    weights: tuple[float, ...]

    def __post_init__(self):
        if len(self.parts) < 1 or len(self.parts) != len(self.weights):
            raise ValueError(f"{len(self.parts)} parts and {len(self.weights)} weights: one "
                             "weight per part, one part at least")
        if not all(isinstance(p, UniformPrior) for p in self.parts):
            raise ValueError("every part of a MixturePrior must be a UniformPrior")
        w = np.asarray(self.weights, dtype=float)
        if not (np.all(w > 0) and abs(w.sum() - 1.0) < 1e-9):
            raise ValueError(f"weights {self.weights!r} must be positive and sum to 1")
        for p in self.parts:
            lo, hi = p._box
            if not np.all(hi > lo):
                raise ValueError(f"part {p!r} has an empty box")

    @property
    def state_halfwidth(self) -> tuple[float, float, float]:
        return self.parts[0].state_halfwidth

    def sample_params(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 4)`` draws of ``[B, C, D, E]``: a part per particle, then a draw in it."""
        which = rng.choice(len(self.parts), size=n, p=np.asarray(self.weights))
        out = np.empty((n, 4))
        for i, part in enumerate(self.parts):
            pick = which == i
            out[pick] = part.sample_params(int(pick.sum()), rng)
        return out

    def contains(self, values: np.ndarray) -> np.ndarray:
        """Mask of particles inside any part."""
        out = self.parts[0].contains(values)
        for part in self.parts[1:]:
            out |= part.contains(values)
        return out

    def log_density(self, values: np.ndarray) -> np.ndarray:
        """Log of the mixture density of each particle's parameters (-inf outside)."""
        dens = np.zeros(len(values))
        for part, level in zip(self.parts, self._levels):
            dens += level * part.contains(values)
        with np.errstate(divide="ignore"):
            return np.log(dens)

    @cached_property
    def _levels(self) -> tuple[float, ...]:
        """Each part's weight over its volume: its density inside its box."""
        return tuple(w / float(np.prod(p._box[1] - p._box[0]))
                     for p, w in zip(self.parts, self.weights))

    sample = UniformPrior.sample      # (the states as the first part's, the parameters mixed)

    def __str__(self) -> str:
        return " + ".join(f"{w:g} x {p}" for p, w in zip(self.parts, self.weights))


#: The paper's prior with a fifth of the particles drawn from :data:`WORLD_PRIOR`:
#: support from ice to dry and from flat to sharp-peaked curves, from the first
#: step (``DCEEController(prior=MIXED_PRIOR)``; measured in ``docs/robustness.md``).
MIXED_PRIOR = MixturePrior((UniformPrior(), WORLD_PRIOR), (0.8, 0.2))


def flat_union(*parts: UniformPrior) -> MixturePrior:
    """A prior uniform over the union of boxes that do not overlap.

    Each box is drawn with a probability in proportion to its volume, so the
    density is the same everywhere in the union: a move from one box into
    another costs nothing in its acceptance.

    Parameters
    ----------
    *parts : UniformPrior
        Boxes in ``[B, C, D, E]`` [-] that share no volume (faces may touch);
        the first one's ``state_halfwidth`` is used.

    Raises
    ------
    ValueError
        When two boxes overlap (their union would not be flat).
    """
    boxes = [p._box for p in parts]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            (lo_i, hi_i), (lo_j, hi_j) = boxes[i], boxes[j]
            if np.all(np.minimum(hi_i, hi_j) > np.maximum(lo_i, lo_j)):
                raise ValueError(f"boxes {parts[i]} and {parts[j]} overlap: "
                                 "their union would not be flat")
    volumes = np.array([float(np.prod(hi - lo)) for lo, hi in boxes])
    return MixturePrior(tuple(parts), tuple(float(v) for v in volumes / volumes.sum()))


#: The paper's box and, joined to it at the same density, low friction with any
#: stiffness: ``D`` from 0.05 to 0.45 with ``B`` up to 60 (above the paper's 21)
#: and ``D`` below the paper's 0.2 at the paper's ``B``.  A tyre's slip stiffness
#: does not fall with the road's grip, so on a slippery road ``B = K / (C D)``
#: is large: the sedan tyre of ``docs/tyres.md`` at a quarter of its grip has
#: ``B`` of about 51.  The filter takes it once its own estimate has shown low
#: friction (:class:`~dcee_abs.estimation.RegularizedParticleFilter`'s
#: ``low_friction_prior``); from the first step it would cost the paper's roads
#: (``docs/tyres.md``).
LOW_FRICTION_PRIOR = flat_union(UniformPrior(), UniformPrior(B=(21.0, 60.0), D=(0.05, 0.45)),
                                UniformPrior(D=(0.05, 0.2)))

#: The priors the filter takes.
PRIORS = (UniformPrior, MixturePrior)

#: Priors by name, for the command line and campaign files (``--prior``, ``prior = "mixed"``).
NAMED_PRIORS = {"paper": UniformPrior(), "world": WORLD_PRIOR, "mixed": MIXED_PRIOR,
                "low-friction": LOW_FRICTION_PRIOR}


def named_prior(prior):
    """``prior`` itself, or the prior of that name in :data:`NAMED_PRIORS`."""
    if isinstance(prior, str):
        try:
            return NAMED_PRIORS[prior]
        except KeyError:
            raise ValueError(f"prior {prior!r} is not one of {', '.join(NAMED_PRIORS)}") from None
    return prior


def physical(values: np.ndarray, keep_sign: bool = False) -> np.ndarray:
    """Mask of particles ``(n, 7)`` whose parameters are physical: ``B > 0, 0 < C <= 2,
    D > 0``; with ``keep_sign`` also :func:`force_keeps_sign`."""
    out = np.empty(len(values), dtype=np.bool_)
    kernels.physical(np.asarray(values, dtype=float), bool(keep_sign), out)
    return out


def force_keeps_sign(params: np.ndarray) -> np.ndarray:
    """Mask of parameter rows ``[B, C, D, E]`` (shape ``(..., 4)``) whose Magic Formula
    brakes at every slip from 0 to a locked wheel.

    The force of eq. (7), ``D sin(C atan(phi))`` with ``phi = (1 - E) B k + E atan(B k)``
    (``k`` the slip's magnitude), has the sign of ``phi`` for ``0 < C <= 2``.  ``phi``
    rises from 0 and, for ``E > 1``, falls again at large ``B k``, so it stays positive
    up to a locked wheel (``k = 1``) exactly when ``(1 - E) B + E atan(B) > 0``.  Every
    ``E <= 1`` (the physical set of Pacejka's Magic Formula, which the surfaces of
    :mod:`dcee_abs.road.surfaces` obey) passes; the paper's prior reaches ``E = 2``,
    where a curve with ``B = 10`` turns to a forward force at a slip of 0.23.
    """
    params = np.asarray(params, dtype=float)
    rows = np.ascontiguousarray(params.reshape(-1, 4))
    out = np.empty(len(rows), dtype=np.bool_)
    kernels.force_sign_kept(rows, out)              # (the one formula, in the kernels)
    return out.reshape(params.shape[:-1])
