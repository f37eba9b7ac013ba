"""Sensor faults: the grammar, and each kind doing what SPEC 12 says to the readings."""

import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from dcee_abs import InputError, make_controller, simulate
from dcee_abs.env import BrakingEnv, as_measurement
from dcee_abs.faults import Fault, FaultySensors, parse_fault
from dcee_abs.sensors import SpeedSensors


class Ramp:
    """Noise-free readings that change every sample: U = 20 - n, omegas 60 - n, 61 - n."""
    variance = (0.04, 0.25, 0.25)

    def __init__(self):
        self.n = 0

    def measure(self, state, rng):
        y = np.array([20.0, 60.0, 61.0]) - self.n
        self.n += 1
        return y


def _readings(fault, n=10, dt=0.1):
    s = FaultySensors(Ramp(), [fault], dt=dt)
    s.reset()
    rng = np.random.default_rng(0)
    return np.array([s.measure(None, rng) for _ in range(n)])


def _clean(n=10):
    return np.array([[20.0, 60.0, 61.0]]) - np.arange(n)[:, None]


@pytest.mark.parametrize("text,check", [
    ("dropout:all@0.3+0.2", lambda y, c: np.all(np.isnan(y[3:5])) and np.array_equal(y[5:], c[5:])),
    ("nan:U@0.3", lambda y, c: np.all(np.isnan(y[3:, 0])) and np.array_equal(y[:, 1:], c[:, 1:])),
    ("zero:omega_r@0.3", lambda y, c: np.all(y[3:, 2] == 0) and np.array_equal(y[:3], c[:3])),
    ("stuck:omega_f@0.3", lambda y, c: np.all(y[3:, 1] == c[2, 1]) and np.array_equal(y[:, 0], c[:, 0])),
    ("bias:U:+10%@0", lambda y, c: np.allclose(y[:, 0], 1.1 * c[:, 0]) and np.array_equal(y[:, 1:], c[:, 1:])),
    ("bias:omega_f:-2.5@0.5", lambda y, c: np.allclose(y[5:, 1], c[5:, 1] - 2.5) and np.array_equal(y[:5], c[:5])),
    ("spike:omega_f:10sigma@0.4", lambda y, c: y[4, 1] == pytest.approx(c[4, 1] + 10 * 0.5)
        and np.array_equal(np.delete(y, 4, axis=0), np.delete(c, 4, axis=0))),
    ("spike:U@0.2+0.3", lambda y, c: np.allclose(y[2:5, 0], c[2:5, 0] + 10 * 0.2)
        and np.array_equal(y[5:], c[5:])),
])
def test_each_fault_does_what_it_says(text, check):
    assert check(_readings(text), _clean())


def test_a_noise_burst_multiplies_the_variance():
    s = FaultySensors(Ramp(), ["noise:all:x10@0"], dt=0.001)
    s.reset()
    rng = np.random.default_rng(1)
    y = np.array([s.measure(None, rng) for _ in range(20000)]) - _clean(20000)
    assert np.allclose(y.var(axis=0), 9 * np.array(Ramp.variance), rtol=0.05)


def test_faults_apply_in_order_and_restart_with_the_run():
    s = FaultySensors(Ramp(), ["bias:U:+1@0", "stuck:U@0.2"], dt=0.1)
    s.reset()
    rng = np.random.default_rng(0)
    first = [s.measure(None, rng)[0] for _ in range(4)]
    assert first[:2] == [21.0, 20.0] and first[2:] == [19.0, 19.0]   # the biased value held
    s.reset()
    assert s.measure(None, rng)[0] == 20.0 - 4 + 1                     # time 0 again


@pytest.mark.parametrize("text", ["bias:U:+10%@0", "stuck:omega_f@0.3", "dropout:all@0.3+0.05",
                                  "spike:omega_f:10sigma@0.4", "noise:all:x10@0",
                                  "zero:omega_r@0.3", "nan:U@0.3+0.2"])
def test_the_issue_s_examples_read_and_write_back(text):
    assert parse_fault(text).text() == text


@pytest.mark.parametrize("text,needle", [
    ("bias:U@0", "needs a value"), ("leak:U@0", "'leak'"), ("bias:V:+1@0", "'V'"),
    ("zero:U:3@0", "takes no value"), ("nan:U@-1", "start '-1'"), ("nan:U@0+0", "duration '0'"),
    ("nan:U@0+x", "'x'"), ("noise:U:x0.5@0", "x1 or more"), ("nan:U", "KIND:SIGNAL"),
    ("bias:U:+inf%@0", "finite"), (3, "must be text"),
])
def test_bad_faults_are_named(text, needle):
    with pytest.raises(InputError, match=needle):
        parse_fault(text)


@given(st.text(max_size=30))
def test_any_fault_text_parses_or_is_named(text):
    try:
        fault = parse_fault(text)
    except InputError as exc:
        assert "\n" not in str(exc)
    else:
        assert isinstance(fault, Fault)


def test_none_is_a_missing_sample():
    assert np.all(np.isnan(as_measurement(None)))
    y = as_measurement([20.0, None, 3])
    assert y[0] == 20.0 and math.isnan(y[1]) and y[2] == 3.0
    with pytest.raises(ValueError, match="not three numbers"):
        as_measurement([1.0, 2.0])


def test_faults_reach_the_closed_loop_and_the_summary():
    sensors = FaultySensors(SpeedSensors(), ["zero:omega_r@0.1"])
    r = simulate(make_controller("bisection"), "dry", 5.0, seed=0, sensors=sensors)
    assert r.summary()["faults"] == "zero:omega_r@0.1"
    k = r["time"] >= 0.1
    assert np.all(r["y_omega_rear"][k] == 0.0) and np.all(r["y_omega_rear"][~k] != 0.0)
    env = BrakingEnv("dry", 5.0, sensors=sensors)      # the clock restarts with each episode
    env.reset(seed=0)
    assert env.measurement[2] != 0.0


def test_without_a_body_speed_sensor_u_comes_from_the_wheels():
    from dcee_abs.control.dcee import DCEEController
    sensors = SpeedSensors(body_speed=False)
    y = sensors.measure(BrakingEnv("dry", 10.0).plant.initial_state(10.0),
                        np.random.default_rng(0))
    assert math.isnan(y[0]) and np.all(np.isfinite(y[1:]))
    for controller in (DCEEController(particles=500), make_controller("bisection")):
        r = simulate(controller, "dry", 10.0, seed=0, sensors=sensors)
        assert r.metrics.stopped and r.metrics.wheel_lock_longest_s == 0.0
        assert r.metrics.distance_ratio < 1.1


def test_the_filter_starts_from_the_wheels_without_u():
    from dcee_abs.estimation import RegularizedParticleFilter
    f = RegularizedParticleFilter(n=200)
    post = f.reset(np.array([np.nan, 33.0, 33.5]), np.random.default_rng(0))
    assert abs(post.mean[0] - 33.5 * f.model.vehicle.R) < 2.0
    with pytest.raises(ValueError, match="no finite speed"):
        f.reset(np.array([np.nan, np.nan, np.nan]), np.random.default_rng(0))
