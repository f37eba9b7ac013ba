"""Brake actuators: the ideal one passes the command; the hydraulic one has the
closed-form response of a dead time, a first-order lag and a rate limit."""

import copy
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from dcee_abs import InputError, make_controller, simulate
from dcee_abs.env import BrakingEnv
from dcee_abs.vehicle.actuator import HydraulicBrake, IdealBrake, parse_actuator

DT = 1e-3


def _response(brake, commands):
    brake.reset(DT, 3000.0)
    means = [brake.apply(c) for c in commands]
    return np.array(means)


def test_the_ideal_brake_is_the_command():
    commands = np.random.default_rng(0).uniform(0, 3000, 50)
    assert np.array_equal(_response(IdealBrake(), commands), commands)


def test_a_pure_lag_follows_its_closed_form():
    tau, c = 0.01, 1000.0
    brake = HydraulicBrake(tau=tau, dead=0.0, rate=math.inf)
    brake.reset(DT, 3000.0)
    ends = []
    for _ in range(60):
        brake.apply(c)
        ends.append(brake.torque)
    k = np.arange(1, 61)
    assert np.allclose(ends, c * (1 - np.exp(-k * DT / tau)), rtol=1e-12)
    # 63 % of the step after one time constant
    assert ends[9] == pytest.approx(c * (1 - math.exp(-1)), rel=1e-12)


@pytest.mark.parametrize("dead", [0.002, 0.005])
def test_a_whole_dead_time_shifts_the_response(dead):
    n = round(dead / DT)
    step = np.full(40, 500.0)
    lagged = _response(HydraulicBrake(tau=0.01, dead=0.0, rate=math.inf), step)
    delayed = _response(HydraulicBrake(tau=0.01, dead=dead, rate=math.inf), step)
    assert np.all(delayed[:n] == 0.0)
    assert np.allclose(delayed[n:], lagged[:-n], rtol=1e-12)


def test_a_fractional_dead_time_blends_two_periods():
    half = _response(HydraulicBrake(tau=1e-9, dead=0.0005, rate=math.inf), [800.0] * 3)
    # a lag of 1 ns is the command itself: the first period sees the step for half of it
    assert half[0] == pytest.approx(0.5 * 800.0 * 0.5, rel=1e-6)   # trapezoid of 0 and 400
    assert half[2] == pytest.approx(800.0, rel=1e-9)


def test_the_rate_limit_bounds_every_change():
    brake = HydraulicBrake(tau=1e-4, dead=0.0, rate=30000.0)
    commands = [3000.0] * 120 + [0.0] * 120
    brake.reset(DT, 3000.0)
    ends = []
    for c in commands:
        brake.apply(c)
        ends.append(brake.torque)
    assert np.max(np.abs(np.diff([0.0, *ends]))) <= 30000.0 * DT + 1e-9
    assert ends[99] == pytest.approx(3000.0)          # full scale in 0.1 s
    assert ends[98] < 3000.0


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 3000), min_size=1, max_size=80),
       st.floats(1e-3, 0.05), st.floats(0, 0.01), st.floats(1e3, 1e6))
def test_the_hydraulic_torque_stays_between_its_commands(commands, tau, dead, rate):
    out = _response(HydraulicBrake(tau=tau, dead=dead, rate=rate), commands)
    assert np.all(np.isfinite(out))
    assert np.all(out >= -1e-9) and np.all(out <= max(commands) + 1e-9)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 3000), min_size=0, max_size=30),
       st.lists(st.floats(0, 3000), min_size=1, max_size=7),
       st.integers(1, 14), st.floats(1e-3, 0.05), st.floats(0, 0.01),
       st.sampled_from([1e3, 3e4, math.inf]))
def test_a_preview_is_the_command_applied_to_a_copy(history, candidates, periods, tau,
                                                    dead, rate):
    """What ``preview`` says a held command gives in its ``periods``-th period is what
    the same brake gives when that command is applied ``periods`` times, to the bit (the
    compiled preview does the Python lag's arithmetic), for one command and for an array
    of them at once; the brake itself is left as it was."""
    brake = HydraulicBrake(tau=tau, dead=dead, rate=rate)
    brake.reset(DT, 3000.0)
    for c in history:
        brake.apply(c)
    state = (brake.torque, list(brake._queue))
    expected = []
    for c in candidates:
        twin = copy.deepcopy(brake)
        for _ in range(periods):
            got = twin.apply(c)
        expected.append(got)
        assert brake.preview(c, periods) == got                 # (to the bit)
    assert list(brake.preview(np.array(candidates), periods)) == expected
    assert (brake.torque, list(brake._queue)) == state
    ideal = IdealBrake()
    ideal.reset(DT, 3000.0)
    assert list(ideal.preview(np.array(candidates), periods)) == candidates


@pytest.mark.parametrize("text,expected", [
    ("ideal", IdealBrake()),
    ("hydraulic", HydraulicBrake()),
    ("hydraulic:tau=0.03", HydraulicBrake(tau=0.03)),
    ("hydraulic:tau=0.01,dead=0.002,rate=30000", HydraulicBrake(0.01, 0.002, 30000.0)),
])
def test_actuator_text(text, expected):
    assert parse_actuator(text) == expected


@pytest.mark.parametrize("text,needle", [
    ("pneumatic", "'pneumatic'"), ("hydraulic:tau=0", "tau=0"), ("hydraulic:tau=-1", "tau=-1"),
    ("hydraulic:dead=-0.1", "dead=-0.1"), ("hydraulic:rate=0", "rate=0"),
    ("hydraulic:tau=x", "'x'"), ("hydraulic:lag=1", "'lag=1'"), ("ideal:tau=1", "no settings"),
    ("", "give ideal"), (None, "give ideal"),
])
def test_bad_actuator_text_is_named(text, needle):
    with pytest.raises(InputError, match=needle):
        parse_actuator(text)


def test_the_environment_applies_the_actuator():
    ideal = simulate(make_controller("bisection"), "dry", 10.0, seed=0)
    assert np.array_equal(ideal["brake_torque"], ideal["torque"])
    assert ideal.summary()["actuator"] == "ideal"
    slow = simulate(make_controller("bisection"), "dry", 10.0, seed=0, actuator="hydraulic")
    assert slow.summary()["actuator"] == "hydraulic:tau=0.01,dead=0.002,rate=30000"
    assert slow["brake_torque"][0] == 0.0 and slow["torque"][0] > 0.0     # the dead time
    assert slow.metrics.stopped and slow.metrics.stop_distance_m > ideal.metrics.stop_distance_m


def test_a_held_command_reaches_the_wheel_through_the_lag():
    env = BrakingEnv("dry", 20.0, actuator=HydraulicBrake(tau=0.01, dead=0.002, rate=math.inf))
    env.reset(seed=0)
    for _ in range(50):
        env.step(500.0)
    assert env.u_prev == pytest.approx(500.0 * (1 - math.exp(-0.048 / 0.01)), rel=0.01)
