"""The filter says when it is lost: its best particle far from the data for a while."""

import math

import numpy as np
import pytest

from dcee_abs import simulate
from dcee_abs.control.dcee import DCEEController
from dcee_abs.estimation import LostMonitor


def test_the_monitor_by_hand():
    m = LostMonitor(sigma=1.5, window=4, fraction=0.5)
    near, far = -0.5 * 3 * 1.0 ** 2, -0.5 * 3 * 2.0 ** 2      # RMS 1 and 2 sigma, 3 components
    assert not m.update(far, 3) and not m.update(far, 3)        # the window is not full yet
    assert m.best_sigma == pytest.approx(2.0)
    m.update(near, 3)
    assert m.update(near, 3)                                     # 2 of 4 far: lost
    assert not m.update(near, 3)                                 # 1 of 4: found again
    assert m.update(-math.inf, 3) is False and m.update(near, 0) is False   # nothing to judge


@pytest.mark.parametrize("road,lost", [("dry", False), ("wet", False), ("12,1.5,0.1,0.5", True)])
def test_dcee_s_filter_knows_when_it_is_lost(road, lost):
    r = simulate(DCEEController(particles=500), road, 8.0, seed=0, t_max=4.0)
    assert bool(np.any(r["est_diag_lost"] == 1.0)) is lost
    assert np.all(np.isfinite(r["est_diag_best_sigma"]))


@pytest.mark.parametrize("road,widens", [("dry", False), ("wet", False), ("12,1.5,0.1,0.5", True)])
def test_a_lost_filter_looks_again_in_the_wide_prior(road, widens):
    r = simulate(DCEEController(particles=500, wide_prior=True), road, 8.0, seed=0, t_max=4.0)
    widened = r["est_diag_widened"]
    assert bool(widened[-1] == 1.0) is widens
    assert np.all(np.diff(widened) >= 0)                 # once widened, for the rest of the run
    if widens:                                           # and then it finds the ice (D = 0.1)
        k = int(np.argmax(widened == 1.0))
        assert r["est_D"][-1] == pytest.approx(0.1, rel=0.25)
        after = r["est_D"][k + 200:]                     # (a retrogressive reset draws the
        assert np.mean(after < 0.2) > 0.9                # whole box again for a moment)


def test_without_a_wide_prior_the_monitor_only_watches():
    a = simulate(DCEEController(particles=300, wide_prior=False, low_friction_prior=False),
                 "12,1.5,0.1,0.5", 8.0, seed=1, t_max=1.0)
    assert np.all(a["est_diag_widened"] == 0.0)
    assert np.all(a["est_D"] >= 0.2 - 1e-12)


@pytest.mark.parametrize("brakes, widens", [("front", True), ("all", False)])
def test_by_default_the_wide_prior_is_on_with_the_front_brakes_only(brakes, widens):
    r = simulate(DCEEController(particles=300), "12,1.5,0.1,0.5", 8.0, seed=1, t_max=1.0,
                 brakes=brakes)
    assert bool(r["est_diag_widened"][-1] == 1.0) is widens
