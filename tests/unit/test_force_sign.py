"""Tyre curves whose force brakes at every slip up to a locked wheel (``keep_force_sign``)."""

import numpy as np
from hypothesis import given, settings, strategies as st

from dcee_abs.estimation import RegularizedParticleFilter, UniformPrior
from dcee_abs.estimation.prior import LOW_FRICTION_PRIOR, WORLD_PRIOR, force_keeps_sign, physical
from dcee_abs.road.tyre import magic_formula
from dcee_abs.vehicle import VehicleParams

PAPER = UniformPrior()
Y0 = np.array([20.0, 68.97, 68.97])
#: Braking slips from nearly 0 to a locked wheel [-] (negative: braking).
SLIPS = -np.linspace(1e-4, 1.0, 4001)


def _brakes_everywhere(B, C, D, E) -> bool:
    """The independent check: the Magic Formula's friction on a fine grid of braking
    slips, every value braking (negative, as the slip)."""
    return bool(np.all(magic_formula(SLIPS, B, C, D, E) < 0.0))


@settings(max_examples=200, deadline=None)
@given(st.floats(1.0, 60.0), st.floats(0.5, 2.0), st.floats(0.05, 1.6), st.floats(-15.0, 2.0))
def test_the_closed_form_agrees_with_the_curve_on_a_grid(B, C, D, E):
    margin = (1.0 - E) * B + E * np.arctan(B)
    if abs(margin) < 1e-3:          # (at the edge the grid's last point decides)
        return
    assert bool(force_keeps_sign(np.array([B, C, D, E]))) == _brakes_everywhere(B, C, D, E)


@settings(max_examples=100, deadline=None)
@given(st.floats(0.1, 100.0), st.floats(-15.0, 1.0))
def test_every_curvature_up_to_one_brakes_everywhere(B, E):
    assert force_keeps_sign(np.array([B, 1.5, 1.0, E]))


def test_the_paper_prior_reaches_curves_that_push_forward():
    # E = 2, B = 10: phi = 2 atan(10 k) - 10 k is 0 at k = 0.2331 and negative beyond
    B, E = 10.0, 2.0
    assert not force_keeps_sign(np.array([B, 1.5, 1.0, E]))
    mu = magic_formula(np.array([-0.2, -0.3]), B, 1.5, 1.0, E)
    assert mu[0] < 0.0 < mu[1]
    x = PAPER.sample(Y0, 20_000, np.random.default_rng(0))
    share = 1.0 - force_keeps_sign(x[:, 3:]).mean()
    assert 0.02 < share < 0.15          # about a twentieth of the paper's box


def test_physical_with_the_sign_is_physical_and_the_sign():
    x = WORLD_PRIOR.sample(Y0, 5000, np.random.default_rng(1))
    assert np.array_equal(physical(x, keep_sign=True), physical(x) & force_keeps_sign(x[:, 3:]))
    assert physical(x).all()


def _filter(keep, prior=PAPER):
    return RegularizedParticleFilter(VehicleParams(), 2000, dt=1e-3, prior=prior,
                                     keep_force_sign=keep)


def test_the_filter_draws_and_moves_only_curves_that_brake():
    for prior in (PAPER, WORLD_PRIOR, LOW_FRICTION_PRIOR):
        f = _filter(True, prior)
        rng = np.random.default_rng(2)
        f.reset(Y0, rng)
        assert force_keeps_sign(f.particles.values[:, 3:]).all()
        assert prior.contains(f.particles.values).all()
        u = 0.0
        for k in range(60):                 # a brake ramp, then a reset asked for
            y = Y0 - np.array([0.01, 0.5, 0.01]) * k
            u += 30.0
            if k == 30:
                f.request_reset()
            f.step(y, u)
            assert force_keeps_sign(f.particles.values[:, 3:]).all()
        assert f.diagnostics["resets"] >= 1
    # the paper's filter keeps them (they are simply unlikely)
    f = _filter(False)
    f.reset(Y0, np.random.default_rng(2))
    assert not force_keeps_sign(f.particles.values[:, 3:]).all()


def test_the_same_seed_gives_the_same_particles():
    a, b = _filter(True), _filter(True)
    a.reset(Y0, np.random.default_rng(5))
    b.reset(Y0, np.random.default_rng(5))
    assert np.array_equal(a.particles.values, b.particles.values)


def test_a_prior_of_forward_curves_only_is_kept_as_it_is():
    # every curve of this box pushes forward somewhere: the redraws give up, the
    # particles stay where the prior put them
    prior = UniformPrior(B=(20.0, 30.0), E=(1.5, 2.0))
    f = _filter(True, prior)
    f.reset(Y0, np.random.default_rng(3))
    assert not force_keeps_sign(f.particles.values[:, 3:]).any()
    assert prior.contains(f.particles.values).all()


def test_dcee_passes_it_to_its_filter_and_says_so():
    from dcee_abs.control.dcee import DCEEController
    assert "brake to a locked wheel" in DCEEController(keep_force_sign=True).describe()
    assert "locked wheel" not in DCEEController().describe()


def test_the_world_box_with_spec_11s_e_brakes_everywhere_and_the_studies_take_it():
    from dcee_abs.estimation.prior import WORLD_PRIOR_E1
    from dcee_abs.experiments import reliability, robustness
    x = WORLD_PRIOR_E1.sample(Y0, 20_000, np.random.default_rng(4))
    assert x[:, 6].max() <= 1.0 and force_keeps_sign(x[:, 3:]).all()
    assert (WORLD_PRIOR_E1.B, WORLD_PRIOR_E1.C, WORLD_PRIOR_E1.D) == (
        WORLD_PRIOR.B, WORLD_PRIOR.C, WORLD_PRIOR.D)
    for study in (reliability, robustness):
        assert study.VARIANTS["dcee+wide-e1"][1]["wide_prior"] is WORLD_PRIOR_E1


def test_dcee_takes_the_world_box_with_e_up_to_one_when_lost_by_default():
    from dcee_abs.control import ControlContext
    from dcee_abs.control.dcee import PAPER_SETTINGS, DCEEController
    from dcee_abs.estimation.prior import WORLD_PRIOR_E1
    from dcee_abs.vehicle import jaguar_xj
    veh = jaguar_xj()

    def wide(**kw):
        c = DCEEController(particles=200, **kw)
        c.reset(ControlContext(veh, 1e-3, veh.brake_torque_max, np.random.default_rng(0)))
        return c.filter.wide_prior
    assert wide() is WORLD_PRIOR_E1
    assert wide(wide_prior=True) is WORLD_PRIOR          # (the box of 0.9.0-0.9.17)
    assert wide(**PAPER_SETTINGS) is None
    assert "world box with E <= 1" in DCEEController().describe()
