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
    assert r.metrics.distance_ratio < 1.25         # (at 80 % of the friction; study worst 1.175)
    assert {BUILD, RELEASE, STEP} <= set(r.signals["ctrl_phase"].astype(int))


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match="a_plus"):
        RuleBasedABS(a_plus=30.0, A_plus=20.0)
    with pytest.raises(ValueError, match="slip_release"):
        RuleBasedABS(slip_release=1.5)


def _drive(c, script, u0=0.0):
    """Step ``c`` through ``script(k) -> (U, omega_f)``; phases and torques."""
    phases, torques = [], []
    for k in range(len(script)):
        U, omega = script[k]
        u = c.step(Measurement(k, k * 1e-3, np.array([U, omega, U / VEH.R]),
                               torques[-1] if torques else u0))
        phases.append(c._front.phase)
        torques.append(u)
    return phases, torques


def _cycle(U=20.0):
    """A wheel that decelerates harder and harder, falls away, then spins back up."""
    R, omega, out = VEH.R, U / VEH.R, []
    for k in range(260):
        if k < 60:
            omega -= 0.03 * (k / 60)
        elif k < 120:
            omega -= 0.15
        else:
            omega = min(omega + 0.3, 0.97 * U / R)
        out.append((U, omega))
    return out


def test_before_the_first_release_an_easing_deceleration_builds_on():
    """The deceleration of the torque rising is not the peak: hold, then build again."""
    c = started(a_minus=20.0)
    U, R = 20.0, VEH.R
    omega, script = U / R, []
    for k in range(150):   # a dip at 35 m/s^2 to 7 % slip, then it follows the body again
        omega = omega - 0.12 if k < 40 else min(omega + 0.12, 0.99 * U / R)
        script.append((U, omega))
    phases, torques = _drive(c, script)
    seen = list(dict.fromkeys(phases))
    assert seen[:2] == [BUILD, HOLD] and RELEASE not in phases and STEP not in phases
    assert phases[-1] == BUILD and torques[-1] > torques[phases.index(HOLD)]
    off = started(a_minus=20.0, first_build=False)
    assert STEP in _drive(off, script)[0]           # (the first version stepped slowly)


def test_the_steps_start_near_the_torque_that_passed_the_peak():
    c = started(a_minus=20.0, slip_release=0.1, reapply=0.9, step_fraction=0.02)
    phases, torques = _drive(c, _cycle())
    start = phases.index(RELEASE)
    memory = torques[start - 1]                     # (the ideal brake: the command)
    assert c._front.memory == pytest.approx(memory)
    first = phases.index(STEP, start)
    assert torques[first] == pytest.approx(0.9 * memory)
    nxt = next(i for i in range(first + 1, len(torques)) if torques[i] != torques[first])
    assert torques[nxt] - torques[first] == pytest.approx(0.02 * memory)


def test_a_hold_keeps_the_pressure_the_lagging_brake_has():
    """With the hydraulic brake told, phase 2 holds the brake's torque, below the
    command of a full-pedal build (the brake lags it)."""
    c = RuleBasedABS(fault_handling=False, a_minus=20.0)
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0),
                           actuator="hydraulic"))
    blind = RuleBasedABS(fault_handling=False, a_minus=20.0, model_actuator=False)
    blind.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0),
                               actuator="hydraulic"))
    phases, torques = _drive(c, _cycle())
    p2, t2 = _drive(blind, _cycle())
    h, hb = phases.index(HOLD), p2.index(HOLD)
    assert h == hb                                  # (same wheel, same thresholds)
    assert torques[h] < torques[h - 1] - 50.0       # back to where the pressure is
    assert t2[h] > t2[h - 1]                        # (blind: the last command, held)


def test_a_slow_slide_past_slip_lock_releases_above_15_kmh_only():
    for U, released in ((10.0, True), (3.0, False)):
        c = started(a_minus=25.0, slip_lock=0.4)
        # the wheel creeps to 45 % slip at 5 m/s^2 of wheel deceleration: never past -a
        script = [(U, U / VEH.R * max(1.0 - 0.0005 * k, 0.55)) for k in range(1000)]
        phases, _ = _drive(c, script)
        assert (RELEASE in phases) is released


def test_with_the_ideal_brake_the_brake_model_changes_nothing():
    a = simulate(RuleBasedABS(), "dry", 20.0, seed=1)
    b = simulate(RuleBasedABS(model_actuator=False), "dry", 20.0, seed=1)
    assert np.array_equal(a["torque"], b["torque"])


def test_bad_new_settings_are_named():
    with pytest.raises(ValueError, match="slip_lock"):
        RuleBasedABS(slip_release=0.2, slip_lock=0.15)
    with pytest.raises(ValueError, match="reapply"):
        RuleBasedABS(reapply=1.2)
    with pytest.raises(ValueError, match="step_fraction"):
        RuleBasedABS(step_fraction=-0.1)


@pytest.mark.parametrize("rerelease", [True, False])
def test_a_wheel_falling_away_again_in_the_hold_is_released_again(rerelease):
    logic = started(a_minus=25.0, slip_release=0.2, rerelease=rerelease)._front
    for a_w, slip in [(-5.0, 0.05)] * 20 + [(-30.0, 0.1), (-30.0, 0.3), (-20.0, 0.3)]:
        logic.update(a_w, slip)                     # build, hold, release, eased: hold
    assert logic.phase == HOLD_ACC
    logic.update(-40.0, 0.3)                         # decelerating hard again, slip high
    assert logic.phase == (RELEASE if rerelease else HOLD_ACC)
