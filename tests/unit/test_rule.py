"""The rule-based ABS (control/rule.py): its wheel acceleration, phases and a stop."""

import numpy as np
import pytest

from dcee_abs import simulate
from dcee_abs.control.base import ControlContext, Measurement
from dcee_abs.control.rule import BUILD, HOLD, RELEASE, HOLD_ACC, STEP, RuleBasedABS
from dcee_abs.vehicle.params import VehicleParams

VEH = VehicleParams()


def started(**kw):
    c = RuleBasedABS(fault_handling=False, **kw)
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0)))
    return c


def test_wheel_acceleration_is_the_slope_of_a_line_through_the_readings():
    c = started(accel_window=0.02)
    for k in range(40):
        a = c._front.wheel_acceleration(60.0 - 100.0 * k * 1e-3)
    assert a == pytest.approx(-100.0, rel=1e-9)
    a = c._front.wheel_acceleration(float("nan"))       # a missing reading repeats the last
    assert np.isfinite(a)


def test_phases_follow_the_wheel():
    """Build until the wheel decelerates past -a, hold, release past the slip
    threshold, hold while it spins up, then step up again."""
    c = started(a_minus=20.0, slip_release=0.1)
    R, U = VEH.R, 20.0
    phases, torques = [], []
    omega = U / R
    for k in range(200):
        t = k * 1e-3
        if k < 60:
            omega -= 0.03 * (k / 60)           # decelerating harder and harder
        elif k < 120:
            omega -= 0.15                       # falling away: slip grows
        else:
            omega = min(omega + 0.3, 0.97 * U / R)   # released: spins back up
        u = c.step(Measurement(k, t, np.array([U, omega, U / R]), torques[-1] if torques else 0.0))
        phases.append(c._front.phase)
        torques.append(u)
    seen = list(dict.fromkeys(phases))
    assert seen[:4] == [BUILD, HOLD, RELEASE, HOLD_ACC] and STEP in seen
    assert max(torques) > torques[phases.index(RELEASE) + 5]


@pytest.mark.parametrize("road", ["dry", "snow"])
def test_rule_abs_stops_without_lock_with_the_hydraulic_brake(road):
    r = simulate(RuleBasedABS(), road, 20.0, seed=0, actuator="hydraulic")
    assert r.metrics.stopped and r.metrics.wheel_lock_longest_s <= 0.1
    assert r.metrics.distance_ratio < 1.5          # (the study's worst: 1.42)
    assert {BUILD, RELEASE, STEP} <= set(r.signals["ctrl_phase"].astype(int))


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match="a_plus"):
        RuleBasedABS(a_plus=30.0, A_plus=20.0)
    with pytest.raises(ValueError, match="slip_release"):
        RuleBasedABS(slip_release=1.5)
