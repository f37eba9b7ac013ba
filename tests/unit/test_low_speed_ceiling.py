"""DCEE's low-speed ceiling (``low_speed_ceiling``): the torque that holds the believed
peak, where it applies, and what it must never do."""

import numpy as np
import pytest

from dcee_abs import make_controller, simulate
from dcee_abs.control.base import ControlContext
from dcee_abs.control.dcee import DEFAULT_LOW_SPEED_CEILING, PAPER_SETTINGS, DCEEController
from dcee_abs.vehicle import VehicleParams

VEH = VehicleParams()


def _reset(c, **context):
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0),
                           **context))
    return c


def test_the_peak_torque_is_the_wheel_equation_at_a_steady_slip():
    # Eq. (6) with d omega / dt = -a / R and a = 2 F / m: u = R F + I_w 2 F / (m R);
    # by hand with Table 1 (R 0.29 m, I_w 1.25 kg m^2, m 1838.35 kg) and F = 6000 N:
    # 1740 N m + 1.25 * 6.52759 / 0.29 = 1768.136 N m.
    c = _reset(DCEEController(particles=100))
    F = 6000.0
    assert c.peak_torque(F) == pytest.approx(1768.136, abs=1e-3)
    # the inertia term is a few per cent: the wheel turns down with the car
    assert 0.0 < c.peak_torque(F) / (VEH.R * F) - 1.0 < 0.05
    assert c.peak_torque(0.0) == 0.0 and c.peak_torque(-5.0) == 0.0


def test_the_ceiling_is_on_by_default_with_the_front_brakes():
    """On for the paper's car as for a late wheel (since 0.9.20; from 0.9.19 only with a
    told lagging brake or toothed rings), off in the paper's settings and with four
    brakes (not measured)."""
    for context in ({}, {"actuator": "hydraulic"}, {"wheel_sensor": "toothed:teeth=48"}):
        assert _reset(DCEEController(particles=100), **context)._ceiling == \
            DEFAULT_LOW_SPEED_CEILING
    assert _reset(DCEEController(particles=100, model_actuator=False),
                  actuator="hydraulic")._ceiling == DEFAULT_LOW_SPEED_CEILING
    assert _reset(DCEEController(particles=100, low_speed_ceiling=True))._ceiling == \
        DEFAULT_LOW_SPEED_CEILING
    assert _reset(DCEEController(particles=100, low_speed_ceiling=(0.9, 3.0)))._ceiling == \
        (0.9, 3.0)
    assert _reset(DCEEController(particles=100, low_speed_ceiling=(1.05, float("inf")))
                  )._ceiling == (1.05, float("inf"))                      # at every speed
    assert _reset(DCEEController(particles=100, low_speed_ceiling=False))._ceiling is None
    assert _reset(DCEEController(particles=100, **PAPER_SETTINGS),
                  actuator="hydraulic")._ceiling is None
    for ceiling in (None, True):
        assert _reset(DCEEController(particles=100, low_speed_ceiling=ceiling),
                      brakes="all")._ceiling is None


@pytest.mark.parametrize("bad", [(0.0, 6.5), (2.5, 6.5), (0.98, 0.0), (0.98, float("nan")),
                                 (0.98,), "high", 0.98])
def test_a_bad_ceiling_is_refused_naming_the_value(bad):
    with pytest.raises(ValueError, match="low_speed_ceiling"):
        DCEEController(low_speed_ceiling=bad)


def test_the_description_says_so():
    assert "believed peak's torque" in DCEEController(low_speed_ceiling=True).describe()
    assert "believed peak's torque" in DCEEController().describe()
    assert "believed peak" not in DCEEController(low_speed_ceiling=False).describe()


def test_the_default_is_the_ceiling_and_above_its_speed_it_changes_nothing():
    """The default builds the same controller as ``True``; from 20 m/s over the first
    0.4 s (the car far above 6.5 m/s) the torques are those without it."""
    a = simulate(make_controller("dcee", particles=300), "wet", 5.0, seed=3, t_max=0.4)
    b = simulate(make_controller("dcee", particles=300, low_speed_ceiling=True), "wet", 5.0,
                 seed=3, t_max=0.4)
    assert np.array_equal(a["torque"], b["torque"])
    fast = simulate(make_controller("dcee", particles=300), "wet", 20.0, seed=3, t_max=0.4)
    off = simulate(make_controller("dcee", particles=300, low_speed_ceiling=False), "wet",
                   20.0, seed=3, t_max=0.4)
    assert np.array_equal(fast["torque"], off["torque"])


def test_below_its_speed_the_command_never_passes_the_ceiling():
    c = DCEEController(particles=300, low_speed_ceiling=(0.95, 8.0))
    r = simulate(c, "dry", 6.0, seed=1, t_max=0.3)
    s = r.signals
    cap = 0.95 * np.array([c.peak_torque(f) for f in s["ctrl_F_star_bar"]])
    below = s["est_U"] < 8.0
    held = s["ctrl_guard_fallback"] == 0          # (the guard's own law when lost)
    assert below.all() and held.any()
    assert np.all(s["torque"][held] <= cap[held] + 1e-9)
    # ... and it binds: without it DCEE asks for more
    free = simulate(DCEEController(particles=300, low_speed_ceiling=False), "dry", 6.0,
                    seed=1, t_max=0.3).signals
    assert np.any(free["torque"] > cap + 1.0)
