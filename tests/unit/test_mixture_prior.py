"""A mixture of uniform priors: draws, support, density, and the filter's moves on it."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from dcee_abs.estimation import (MIXED_PRIOR, GaussianLikelihood, MixturePrior,
                                  RegularizedParticleFilter, UniformPrior)
from dcee_abs.estimation.prior import WORLD_PRIOR
from dcee_abs.vehicle import VehicleParams

PAPER = UniformPrior()
Y0 = np.array([20.0, 68.97, 68.97])


def _volume(p):
    return (p.B[1] - p.B[0]) * (p.C[1] - p.C[0]) * (p.D[1] - p.D[0]) * (p.E[1] - p.E[0])


def test_each_part_gets_its_share_of_the_draws():
    x = MIXED_PRIOR.sample(Y0, 200_000, np.random.default_rng(0))
    inner = PAPER.contains(x)
    # a world draw falls in the paper's box with the ratio of the volumes
    expected = 0.8 + 0.2 * _volume(PAPER) / _volume(WORLD_PRIOR)
    assert abs(inner.mean() - expected) < 0.005
    assert MIXED_PRIOR.contains(x).all()
    assert np.all(np.abs(x[:, :3] - Y0) <= np.asarray(PAPER.state_halfwidth))


def test_the_density_is_the_weighted_sum_of_the_boxes():
    x = MIXED_PRIOR.sample(Y0, 1000, np.random.default_rng(1))
    inner = PAPER.contains(x)
    both = math.log(0.8 / _volume(PAPER) + 0.2 / _volume(WORLD_PRIOR))
    world = math.log(0.2 / _volume(WORLD_PRIOR))
    d = MIXED_PRIOR.log_density(x)
    assert np.allclose(d[inner], both) and np.allclose(d[~inner], world)
    outside = x[:1].copy()
    outside[0, 5] = 3.0                       # D = 3: in no box
    assert MIXED_PRIOR.log_density(outside)[0] == -math.inf
    assert not MIXED_PRIOR.contains(outside)[0]


@pytest.mark.parametrize("kw", [dict(parts=(PAPER,), weights=(0.5, 0.5)),
                                dict(parts=(PAPER, WORLD_PRIOR), weights=(0.7, 0.2)),
                                dict(parts=(PAPER, WORLD_PRIOR), weights=(1.2, -0.2)),
                                dict(parts=(PAPER, "world"), weights=(0.5, 0.5)),
                                dict(parts=(UniformPrior(D=(1.0, 1.0)),), weights=(1.0,))])
def test_bad_mixtures_are_refused(kw):
    with pytest.raises(ValueError):
        MixturePrior(**kw)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.01, 0.99), st.integers(1, 500), st.integers(0, 2**32 - 1))
def test_every_draw_lies_in_the_support_with_a_finite_density(share, n, seed):
    prior = MixturePrior((PAPER, WORLD_PRIOR), (1.0 - share, share))
    x = prior.sample(Y0, n, np.random.default_rng(seed))
    assert x.shape == (n, 7) and prior.contains(x).all()
    assert np.all(np.isfinite(prior.log_density(x)))


def test_one_seed_gives_the_same_draws():
    a = MIXED_PRIOR.sample(Y0, 100, np.random.default_rng(7))
    b = MIXED_PRIOR.sample(Y0, 100, np.random.default_rng(7))
    assert np.array_equal(a, b)


class _Flat(GaussianLikelihood):
    """A likelihood that says nothing: the moves' target is then the prior alone."""

    def log_likelihood(self, states, y, scale=None):
        return np.zeros(len(states))


def test_the_moves_keep_the_mixture_as_it_is_when_the_data_say_nothing():
    # MH with the mixture's density in its acceptance leaves the mixture invariant; a
    # flat target over the union would drift the particles out of the dense box (to
    # its share of the volume, 0.15).
    f = RegularizedParticleFilter(VehicleParams(), 2000, dt=1e-3, prior=MIXED_PRIOR,
                                  likelihood=_Flat())
    rng = np.random.default_rng(3)
    f.reset(Y0, rng)
    start = PAPER.contains(f.particles.values).mean()
    w = np.full(2000, 1.0 / 2000)
    for _ in range(40):
        f._resample_move(Y0, w, np.zeros(2000))
    assert MIXED_PRIOR.contains(f.particles.values).all()
    assert abs(PAPER.contains(f.particles.values).mean() - start) < 0.05


def test_dcee_takes_a_prior_by_name_and_names_a_wrong_one():
    from dcee_abs.control.dcee import DCEEController
    assert DCEEController(prior="mixed").prior is MIXED_PRIOR
    assert DCEEController(prior="world").prior is WORLD_PRIOR
    assert "0.8 x UniformPrior" in DCEEController(prior="mixed").describe()
    with pytest.raises(ValueError, match="'wide' is not one of paper, world, mixed"):
        DCEEController(prior="wide")
