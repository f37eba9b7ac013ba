"""The low-friction prior: a flat union of boxes, taken by the filter once its own
estimate shows low grip (a slippery road's tyre is stiff for its friction)."""

import math

import numpy as np
import pytest

from dcee_abs import simulate
from dcee_abs.control.dcee import DCEEController
from dcee_abs.estimation import RegularizedParticleFilter, UniformPrior
from dcee_abs.estimation.prior import LOW_FRICTION_PRIOR, NAMED_PRIORS, flat_union

PAPER = UniformPrior()
Y0 = np.array([20.0, 68.97, 68.97])


def _point(B, C, D, E):
    return np.array([[20.0, 68.97, 68.97, B, C, D, E]])


def test_the_union_is_flat_and_covers_stiff_low_grip_tyres():
    inside = [(10.0, 1.4, 1.0, 0.0),        # the paper's box
              (51.0, 1.5, 0.25, 0.0),       # the sedan tyre at a quarter of its grip
              (10.0, 1.4, 0.1, 0.0)]        # ice at the paper's stiffness
    d = [float(LOW_FRICTION_PRIOR.log_density(_point(*p))[0]) for p in inside]
    assert np.all(np.isfinite(d)) and np.allclose(d, d[0])
    # the volume of the union, by hand: the paper's box and the two low-grip boxes
    cE = (1.601 - 1.2601) * 14.0
    volume = cE * (17.0 * 1.4 + 39.0 * 0.4 + 17.0 * 0.15)
    assert d[0] == pytest.approx(-math.log(volume))
    for outside in [(51.0, 1.5, 0.8, 0.0), (61.0, 1.5, 0.25, 0.0), (10.0, 1.4, 0.01, 0.0)]:
        assert LOW_FRICTION_PRIOR.log_density(_point(*outside))[0] == -np.inf
    assert NAMED_PRIORS["low-friction"] is LOW_FRICTION_PRIOR


def test_draws_fall_in_each_box_with_its_share_of_the_volume():
    x = LOW_FRICTION_PRIOR.sample(Y0, 200_000, np.random.default_rng(0))
    share = float(LOW_FRICTION_PRIOR.weights[0])
    assert abs(PAPER.contains(x).mean() - share) < 0.005
    assert LOW_FRICTION_PRIOR.contains(x).all()


def test_overlapping_boxes_are_refused():
    with pytest.raises(ValueError, match="overlap"):
        flat_union(PAPER, UniformPrior(B=(15.0, 60.0)))
    flat_union(PAPER, UniformPrior(B=(21.0, 60.0)))       # faces may touch


@pytest.mark.parametrize("kw", [{"low_friction_D": 0.0}, {"low_friction_time": -1.0},
                                {"low_friction_prior": "paper"}])
def test_bad_low_friction_settings_are_named(kw):
    with pytest.raises(ValueError, match="low_friction"):
        RegularizedParticleFilter(n=100, **kw)


def test_dcee_refuses_a_low_friction_prior_that_is_not_one():
    with pytest.raises(ValueError, match="low_friction_prior"):
        DCEEController(low_friction_prior="world")


@pytest.mark.parametrize("road,low", [("dry", False), ("wet", False), ("snow", True)])
def test_the_filter_takes_the_low_friction_prior_after_a_tenth_of_a_second_of_low_grip(road, low):
    r = simulate(DCEEController(particles=300), road, 10.0, seed=0, t_max=0.6)
    flag = r["est_diag_low_friction"]
    assert bool(flag[-1] == 1.0) is low
    assert np.all(np.diff(flag) >= 0)                     # once taken, for the rest of the run
    if low:
        k = int(np.argmax(flag == 1.0))
        assert r["time"][k] >= 0.1                        # (E[D] below 0.45 for 0.1 s first)
        assert np.all(r["est_diag_widened"] == 0.0)       # not the lost filter's wide prior


def test_off_with_four_brakes_and_in_the_paper_s_settings():
    four = simulate(DCEEController(particles=300), "snow", 10.0, seed=0, t_max=0.4,
                    brakes="all")
    off = simulate(DCEEController(particles=300, low_friction_prior=False), "snow", 10.0,
                   seed=0, t_max=0.4)
    for r in (four, off):
        assert np.all(r["est_diag_low_friction"] == 0.0)
    assert np.all(off["est_B"] <= 21.0 + 1e-9)


def test_on_a_stiff_slippery_tyre_the_estimate_leaves_the_paper_s_box():
    # B 50, D 0.25: the filter's B was held below the paper's 21 before.  At the
    # peak B is weakly seen and wanders (seed 0's last 0.3 s: 23 at 0.9.15, 28 at
    # 0.9.14), so three seeds: each out of the box, together well out of it.
    last = []
    for seed in range(3):
        r = simulate(DCEEController(particles=500), "50,1.6,0.25,0.5", 20.0, seed=seed,
                     t_max=1.5)
        assert r["est_diag_low_friction"][-1] == 1.0
        assert r.metrics.wheel_lock_s == 0.0
        last.append(np.mean(r["est_B"][-300:]))
    assert min(last) > 21.0 and np.mean(last) > 25.0
