"""The filter says when it is lost: its best particle far from the data for a while."""

import math

import numpy as np
import pytest

from dcee_abs import simulate
from dcee_abs.control.dcee import DCEEController
from dcee_abs.estimation import LostMonitor
from dcee_abs.estimation.prior import LOW_FRICTION_PRIOR as LOW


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
        # (the median of the last second, not its last sample: where the guard lets the
        # wheel run back to slip 0.03, the data no longer pin D, and at 0.9.11 the last
        # sample of this run was 0.132 in a second whose median is 0.100)
        assert np.median(r["est_D"][-1000:]) == pytest.approx(0.1, rel=0.25)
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


class _ResetsAt:
    """A retrogressive trigger that fires at the given updates."""

    needs_P = False

    def __init__(self, updates):
        self.updates, self.k = set(updates), 0

    def reset(self):
        self.k = 0

    def fires(self, P, **_):
        self.k += 1
        return self.k in self.updates


def _widened_after(resets, **kw):
    """Run a filter on a rolling wheel with resets at ``resets`` (updates); the
    ``widened`` diagnostic at each update."""
    from dcee_abs.estimation import RegularizedParticleFilter
    from dcee_abs.estimation.prior import WORLD_PRIOR
    f = RegularizedParticleFilter(n=200, trigger=_ResetsAt(resets), wide_prior=WORLD_PRIOR, **kw)
    rng = np.random.default_rng(0)
    y = np.array([20.0, 20.0 / 0.29, 20.0 / 0.29])
    f.reset(y, rng)
    out = []
    for _ in range(max(resets) + 3):
        f.step(y, 0.0)
        out.append(f.diagnostics["widened"])
    return np.array(out)


def test_four_resets_within_a_second_take_the_wide_prior():
    """No belief the prior holds lasts: the road is outside it (0.9.10)."""
    w = _widened_after([100, 300, 500, 700])
    assert w[700] == 1.0 and w[699] == 0.0          # at the update after the fourth
    assert _widened_after([100, 300, 500]).max() == 0.0
    assert _widened_after([100, 450, 800, 1150, 1500]).max() == 0.0   # 0.35 s apart
    assert _widened_after([100, 300, 500, 700], widen_resets=None).max() == 0.0
    with pytest.raises(ValueError, match="widen_resets"):
        _widened_after([1], widen_resets=1)


def test_two_resets_at_the_start_take_the_wide_prior():
    """``start_widen=(2, 0.5)``: within the first 0.5 s (500 updates) the second reset
    takes the wide prior; later two resets in a second do not, nor do two early ones
    without it; bad settings are named."""
    w = _widened_after([100, 300], start_widen=(2, 0.5))
    assert w[300] == 1.0 and w[299] == 0.0          # at the update after the second
    assert _widened_after([100, 300]).max() == 0.0
    assert _widened_after([100, 600], start_widen=(2, 0.5)).max() == 0.0   # the 2nd late
    assert _widened_after([700, 900], start_widen=(2, 0.5)).max() == 0.0
    assert _widened_after([100, 200, 300], start_widen=(3, 0.5))[300] == 1.0
    assert _widened_after([100, 200], start_widen=(3, 0.5)).max() == 0.0
    # with no count at all there is nothing to start earlier
    assert _widened_after([100, 300], start_widen=(2, 0.5), widen_resets=None).max() == 0.0
    # not while the low-friction prior's count runs (here it runs from the first update
    # and takes that prior at update 200); under that prior the rule acts again
    low = dict(low_friction_prior=LOW, low_friction_D=10.0, low_friction_time=0.2)
    assert _widened_after([50, 100], start_widen=(2, 0.5), **low).max() == 0.0
    w = _widened_after([50, 100, 300, 400], start_widen=(2, 0.5), **low)
    assert w.max() == 1.0 and w[:399].max() == 0.0       # at the second under that prior
    assert _widened_after([50, 100, 300, 400], **low).max() == 0.0
    for bad in [(1, 0.5), (2, 0.0), (2.5, 0.5), (True, 0.5), (2, math.inf), "2,0.5"]:
        with pytest.raises(ValueError, match="start_widen"):
            _widened_after([1], start_widen=bad)


def test_dcee_passes_its_start_rule_to_the_filter():
    """DCEE's default is (2, 0.5); the paper's settings and ``start_widen=False`` have
    none; a bad setting is named."""
    from dcee_abs.control.base import ControlContext
    from dcee_abs.control.dcee import DEFAULT_START_WIDEN, PAPER_SETTINGS
    from dcee_abs.vehicle import VehicleParams
    veh = VehicleParams()

    def filter_of(c):
        c.reset(ControlContext(veh, 1e-3, veh.brake_torque_max, np.random.default_rng(0)))
        return c.filter

    assert DEFAULT_START_WIDEN == (2, 0.5)
    assert filter_of(DCEEController(particles=100)).start_widen == (2, 0.5)
    assert filter_of(DCEEController(particles=100, start_widen=(3, 0.2))).start_widen == (3, 0.2)
    assert filter_of(DCEEController(particles=100, start_widen=False)).start_widen is None
    assert filter_of(DCEEController(particles=100, **PAPER_SETTINGS)).start_widen is None
    assert "2 resets in the first 0.5 s" in DCEEController().describe()
    with pytest.raises(ValueError, match="start_widen"):
        DCEEController(start_widen=(1, 0.5))


def test_the_low_friction_prior_s_resets_count_anew():
    """The switch to the low-friction prior is itself a reset and starts a new count:
    three resets before it and one after do not widen; four after do."""
    kw = dict(low_friction_prior=LOW, low_friction_D=10.0, low_friction_time=0.2)
    assert _widened_after([50, 100, 150, 400], **kw).max() == 0.0
    assert _widened_after([50, 100, 150, 400, 500, 600, 700], **kw)[-1] == 1.0


def test_the_edge_monitor_by_hand():
    """At the edge only with all three of B, C and D past their lines, for ``steps``
    updates in a row; a break starts the count again."""
    from dcee_abs.estimation import EdgeMonitor
    m = EdgeMonitor(steps=3)
    corner, snow = (44.0, 1.56, 0.43), (20.0, 1.54, 0.30)
    assert not m.update(*corner) and not m.update(*corner)
    assert m.update(*corner) and m.held
    assert not m.update(*snow) and not m.held
    for one_short in ((20.9, 1.56, 0.43), (44.0, 1.49, 0.43), (44.0, 1.56, 0.39)):
        m.reset()
        assert not any(m.update(*one_short) for _ in range(5))
    for bad in (dict(steps=0), dict(steps=1.5), dict(steps=True), dict(D_min=math.nan)):
        with pytest.raises(ValueError):
            EdgeMonitor(**bad)


def test_a_belief_held_at_the_low_friction_corner_takes_the_wide_prior():
    """A filter whose first prior is that corner takes the low-friction prior (E[D] <
    0.45 for 0.1 s), stays there, and with an edge monitor then takes the wide prior;
    without one, or without a wide prior, it does not."""
    from dcee_abs.estimation import EdgeMonitor, RegularizedParticleFilter, UniformPrior
    from dcee_abs.estimation.prior import WORLD_PRIOR_E1
    from dcee_abs.vehicle import jaguar_xj
    VEH = jaguar_xj()

    def corner():
        return UniformPrior(B=(40.0, 48.0), C=(1.55, 1.6), D=(0.41, 0.45), E=(-5.0, -3.0))

    def widened(**kw):                  # (two priors alike, the second taken after 0.1 s)
        f = RegularizedParticleFilter(VEH, 300, prior=corner(),
                                      low_friction_prior=corner(), trigger=None, **kw)
        rolling = np.array([20.0, 20.0 / VEH.R, 20.0 / VEH.R])       # coasting at 20 m/s
        f.reset(rolling, np.random.default_rng(0))
        seen = []
        for _ in range(400):
            f.step(rolling, 0.0)
            d = f.diagnostics
            assert not d["lost"]                     # (so only the edge can widen it)
            seen.append((d["low_friction"], d["widened"]))
        return seen

    seen = widened(wide_prior=WORLD_PRIOR_E1, edge=EdgeMonitor())
    first_low = next(k for k, (low, _) in enumerate(seen) if low)
    first_wide = next(k for k, (_, wide) in enumerate(seen) if wide)
    assert 90 <= first_low <= 110                    # E[D] < 0.45 for 0.1 s
    assert first_wide == first_low + EdgeMonitor().steps   # 200 updates at the corner
    assert not any(w for _, w in widened(wide_prior=WORLD_PRIOR_E1))
    assert not any(w for _, w in widened(edge=EdgeMonitor()))
    with pytest.raises(ValueError, match="edge"):
        RegularizedParticleFilter(jaguar_xj(), 100, edge=LostMonitor())


def test_the_edge_monitor_s_lines_sit_at_the_default_priors_corner():
    """The monitor's lines are read off the default priors (its docstring): B_min is
    the paper box's top, so only the low-friction prior's stiff box lies beyond it;
    C_min and D_min lie inside that stiff box, below its tops, so its corner is
    reachable; and snow's belief (B 20, C 1.54, D 0.3) is short of the D line.  A
    prior changed without the monitor fails here."""
    from dcee_abs.estimation import EdgeMonitor, UniformPrior
    from dcee_abs.estimation.prior import LOW_FRICTION_PRIOR
    m, paper = EdgeMonitor(), UniformPrior()
    assert m.B_min == paper.B[1]
    stiff = [p for p in LOW_FRICTION_PRIOR.parts if p.B[0] >= paper.B[1]]
    assert len(stiff) == 1
    (box,) = stiff
    assert box.C[0] < m.C_min < box.C[1] and box.D[0] < m.D_min < box.D[1]
    assert box.B[1] > m.B_min
    assert not m.update(20.0, 1.54, 0.30)
