"""DCEE's collapse ceiling (``collapse_ceiling``): how far a curve falls behind its peak,
when the ceiling applies, and what it must never do."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcee_abs import make_controller, simulate
from dcee_abs.control.base import ControlContext
from dcee_abs.control.dcee import (COLLAPSE_SLIP_FACTOR, DEFAULT_COLLAPSE_CEILING,
                                   PAPER_SETTINGS, DCEEController)
from dcee_abs.road.tyre import friction_behind_peak, magic_formula, magic_formula_peak_slip
from dcee_abs.vehicle import VehicleParams

VEH = VehicleParams()
#: A sharp curve of SPEC 11's world (C 1.89, E -9.1, peak slip 0.024): the worst world run.
SHARP = "24.7775,1.89113,1.30152,-9.11641"


def _reset(c, **context):
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0),
                           **context))
    return c


def _on_a_grid(B, C, E, factor=2.0):
    """The same share found without the closed form: the peak on a dense slip grid."""
    k = np.linspace(1e-5, 1.0, 400_001)
    mu = magic_formula(k, B, C, 1.0, E)
    peak = k[np.argmax(mu)]
    return float(magic_formula(factor * peak, B, C, 1.0, E))


@pytest.mark.parametrize("curve, expected", [
    ((5.0, 1.4601, -10.3522), 0.872),       # the paper's dry
    ((10.695, 1.4, -3.5), 0.922),           # wet
    ((20.0, 1.5354, 0.8525), 0.979),        # snow
    ((24.7775, 1.89113, -9.11641), 0.595),  # the sharp world curve
])
def test_the_share_behind_the_peak_matches_a_grid_search(curve, expected):
    got = friction_behind_peak(*curve)
    assert got == pytest.approx(expected, abs=5e-4)
    assert got == pytest.approx(_on_a_grid(*curve), abs=2e-4)


@settings(max_examples=60, deadline=None)
@given(B=st.floats(4.0, 30.0), C=st.floats(1.05, 2.0), E=st.floats(-15.0, 1.0),
       factor=st.floats(1.2, 4.0))
def test_the_share_is_the_curve_at_that_slip_over_its_peak(B, C, E, factor):
    got = friction_behind_peak(B, C, E, factor)
    assert -1.0 <= got <= 1.0 + 1e-12
    k = np.linspace(1e-5, 1.0, 200_001)
    mu = magic_formula(k, B, C, 1.0, E)
    peak_mu = float(np.max(mu))
    # (still rising at full slip, its peak just beyond it: B 4, C 1.18, E 0 peaks at slip
    # 1.005, where the grid's largest value, at slip 1, is within 1e-5 of D)
    rising = int(np.argmax(mu)) == k.size - 1
    if peak_mu < 0.999 or rising:
        assert got == 1.0                   # no peak within full slip (E <= 1: none at all)
    elif peak_mu > 0.99999:
        assert got == pytest.approx(_on_a_grid(B, C, E, factor), abs=2e-3)


def test_a_curve_without_a_peak_keeps_all_of_it():
    assert friction_behind_peak(10.0, 1.0, 0.0) == 1.0       # C <= 1: rises to full slip
    assert friction_behind_peak(10.0, 0.8, -2.0) == 1.0


@pytest.mark.parametrize("factor", [1.0, 0.5, -2.0, float("nan"), float("inf")])
def test_a_factor_not_beyond_the_peak_is_refused_naming_it(factor):
    with pytest.raises(ValueError, match=f"factor {factor!r}"):
        friction_behind_peak(10.0, 1.9, -1.0, factor)


@pytest.mark.parametrize("curve", [(10.0, 1.9, 1.0), (24.7775, 1.89113, -9.11641),
                                   (5.0, 1.4, -3.0), (10.0, 1.0, 0.0)])
def test_a_peak_slip_given_is_the_one_it_would_find(curve):
    peak = magic_formula_peak_slip(*curve)
    assert friction_behind_peak(*curve, 2.0, peak) == friction_behind_peak(*curve, 2.0)
    if peak < 1.0:                      # and it is used as given, not found again
        assert friction_behind_peak(*curve, 2.0, 0.5 * peak) == pytest.approx(1.0, abs=1e-9)


def test_the_ceiling_is_on_by_default_with_the_front_brakes():
    for context in ({}, {"actuator": "hydraulic"}, {"wheel_sensor": "toothed:teeth=48"}):
        assert _reset(DCEEController(particles=100), **context)._collapse == \
            DEFAULT_COLLAPSE_CEILING
    assert _reset(DCEEController(particles=100, collapse_ceiling=True))._collapse == \
        DEFAULT_COLLAPSE_CEILING
    assert _reset(DCEEController(particles=100, collapse_ceiling=(1.0, 0.6)))._collapse == \
        (1.0, 0.6)
    assert _reset(DCEEController(particles=100, collapse_ceiling=False))._collapse is None
    assert _reset(DCEEController(particles=100, **PAPER_SETTINGS))._collapse is None
    for ceiling in (None, True):
        assert _reset(DCEEController(particles=100, collapse_ceiling=ceiling),
                      brakes="all")._collapse is None


@pytest.mark.parametrize("bad", [(0.0, 0.75), (2.5, 0.75), (1.05, 0.0), (1.05, 1.5),
                                 (1.05, float("nan")), (1.05,), "high", 1.05])
def test_a_bad_ceiling_is_refused_naming_the_value(bad):
    with pytest.raises(ValueError, match="collapse_ceiling"):
        DCEEController(collapse_ceiling=bad)


def test_the_description_says_so():
    assert "twice its peak slip" in DCEEController().describe()
    assert "twice its peak slip" not in DCEEController(collapse_ceiling=False).describe()


def test_on_the_papers_wet_road_it_changes_nothing():
    """The wet belief keeps about 0.92 of its peak at twice its slip: the gate stays shut,
    and the torques are those without the ceiling, to the bit."""
    on = simulate(make_controller("dcee", particles=300), "wet", 20.0, seed=3, t_max=0.4)
    off = simulate(make_controller("dcee", particles=300, collapse_ceiling=False), "wet",
                   20.0, seed=3, t_max=0.4)
    assert np.array_equal(on["torque"], off["torque"])


def test_on_a_sharp_curve_the_command_never_passes_the_ceiling_while_the_belief_collapses():
    c = DCEEController(particles=300)
    s = simulate(c, SHARP, 20.0, seed=1, t_max=0.8).signals
    share, threshold = DEFAULT_COLLAPSE_CEILING
    behind = np.array([friction_behind_peak(B, C, E, COLLAPSE_SLIP_FACTOR)
                       for B, C, E in zip(s["est_B"], s["est_C"], s["est_E"])])
    gated = behind < threshold
    cap = share * np.array([c.peak_torque(f) for f in s["ctrl_F_star_bar"]])
    held = gated & (s["ctrl_guard_fallback"] == 0)
    assert held.sum() > 100                 # the belief finds the collapse within 0.8 s
    # (the guard's floor, a few tens of N m, may lift a command that was cut to nothing)
    assert np.all(s["torque"][held] <= np.maximum(cap[held], c.guard._floor) + 1e-9)
    # ... and it binds: without it DCEE asks for more on the same curve
    free = simulate(DCEEController(particles=300, collapse_ceiling=False), SHARP, 20.0,
                    seed=1, t_max=0.8).signals
    f_behind = np.array([friction_behind_peak(B, C, E, COLLAPSE_SLIP_FACTOR)
                         for B, C, E in zip(free["est_B"], free["est_C"], free["est_E"])])
    f_cap = share * np.array([c.peak_torque(f) for f in free["ctrl_F_star_bar"]])
    assert np.any((free["torque"] > f_cap + 1.0) & (f_behind < threshold))


def test_it_is_off_while_the_fault_handling_doubts_a_sensor():
    c = DCEEController(particles=100)
    _reset(c)
    assert not c._sensors_doubted()
    c.faults.monitor.noise_scale[1] = 10.0       # a noisy wheel-speed channel declared
    assert c._sensors_doubted()
    c.faults.monitor.noise_scale[1] = 1.0
    c.faults.monitor.status[0] = "stuck"
    assert c._sensors_doubted()
    assert not _reset(DCEEController(particles=100, fault_handling=False))._sensors_doubted()
