"""BrakingEnv: the stepwise world behind simulate()."""

import math

import numpy as np
import pytest

from dcee_abs import InputError, make_controller, simulate
from dcee_abs.control.base import ControlContext, Measurement
from dcee_abs.env import BrakingEnv


def episode(controller, road, v0, seed):
    """A closed loop written by hand over the environment, as a user would."""
    env = BrakingEnv(road, v0)
    y, info = env.reset(seed=seed)
    controller.reset(ControlContext(env.vehicle, env.dt, env.u_max, env.streams.controller))
    xs, ys, us, rewards = [], [], [], []
    u_prev, done = 0.0, False
    while not done:
        truth = env.truth() if controller.needs_truth else None
        u = controller.step(Measurement(env.k, env.t, y, u_prev, truth))
        u = min(max(float(u), 0.0), env.u_max)
        xs.append(env.state[0])
        ys.append(y[0])
        us.append(u)
        y, reward, terminated, truncated, info = env.step(u)
        rewards.append(reward)
        done = terminated or truncated
        u_prev = u
    return env, info, np.array(xs), np.array(ys), np.array(us), np.array(rewards)


@pytest.mark.parametrize("name,road", [("oracle", "dry->wet@0.5s"), ("csp", "wet")])
def test_a_seeded_episode_is_simulate_to_the_bit(name, road):
    env, info, x, y, u, _ = episode(make_controller(name), road, 8.0, seed=5)
    r = simulate(make_controller(name), road, 8.0, seed=5)
    assert np.array_equal(x, r["x"]) and np.array_equal(y, r["y_U"])
    assert np.array_equal(u, r["torque"])
    assert info["stop_distance_m"] == r.metrics.stop_distance_m
    assert info["stop_time_s"] == r.metrics.stop_time_s


def test_terminated_at_the_stop_speed_with_the_crossing_interpolated():
    env, info, x, *_ = episode(make_controller("oracle"), "dry", 6.0, seed=1)
    assert env.state[3] <= env.v_stop < 6.0
    assert x[-1] <= info["stop_distance_m"] <= env.state[0]
    assert (env.k - 1) * env.dt <= info["stop_time_s"] <= env.k * env.dt


def test_truncated_at_t_max():
    env = BrakingEnv("dry", 20.0, t_max=0.05)
    env.reset(seed=0)
    flags = [env.step(0.0)[2:4] for _ in range(50)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])


def test_reward_is_utilisation_minus_one_and_lock_costs_more():
    *_, r_oracle = episode(make_controller("oracle"), "dry", 10.0, seed=2)
    *_, r_lock = episode(make_controller("none"), "dry", 10.0, seed=2)
    assert np.all(r_oracle <= 0) and np.all(r_lock >= -2)
    assert r_oracle[50:].mean() > -0.05                 # the oracle holds the peak
    assert r_lock.min() < -1.0                          # locked wheels pay the penalty
    assert r_oracle.sum() > r_lock.sum()


def test_reset_seeds_reproduce_and_none_continues():
    env = BrakingEnv("wet", 10.0)
    a = env.reset(seed=3)[0]
    assert np.array_equal(env.reset(seed=3)[0], a)
    b = env.reset()[0]                                  # the same streams, continued
    assert not np.array_equal(a, b)
    g = np.random.default_rng(7)
    env.reset(seed=g)
    assert env.streams.sensors is g and env.streams.controller is None


def test_reset_options_change_the_stop():
    env = BrakingEnv("dry", 10.0)
    env.reset(seed=0, options={"v0": 15.0, "road": "snow"})
    assert env.state[3] == 15.0 and env.front_surface.name == "snow"
    assert env.bound.distance > BrakingEnv("dry", 15.0).bound.distance
    with pytest.raises(InputError, match="unknown reset option"):
        env.reset(options={"speed": 3.0})


@pytest.mark.parametrize("kwargs,needle", [
    ({"v0": 0.3}, "above the stop speed"),
    ({"v0": math.nan}, "initial speed"),
    ({"v0": 5.0, "v_stop": -1.0}, "stop speed"),
    ({"v0": 5.0, "t_max": math.inf}, "t_max"),
    ({"v0": 5.0, "dt": 0.0}, "control period"),
])
def test_bad_settings_are_named(kwargs, needle):
    with pytest.raises(InputError, match=needle):
        BrakingEnv("dry", **kwargs)


@pytest.mark.parametrize("seed", [-1, 1.5, "x", True])
def test_bad_seed_is_named(seed):
    with pytest.raises(InputError, match="seed"):
        BrakingEnv("dry", 5.0).reset(seed=seed)


@pytest.mark.parametrize("v0", [200.01, 1e6, 1.3407807929942597e+154])
def test_a_speed_beyond_any_car_is_refused(v0):
    with pytest.raises(InputError, match="above 200 m/s"):
        BrakingEnv("dry", v0)


@pytest.mark.parametrize("torque", [math.nan, math.inf, None, 1 + 0j, np.array([1.0, 2.0, 3.0]),
                                    np.array([300.0]), "300", True, (1.0, None)])
def test_a_torque_that_is_not_one_real_number_is_refused(torque):
    env = BrakingEnv("dry", 5.0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="torque .* not a finite real number"):
        env.step(torque)


@pytest.mark.parametrize("torque", [300, 300.0, np.float32(300.0), np.array(300.0), np.int64(300)])
def test_real_scalars_are_torques(torque):
    env = BrakingEnv("dry", 5.0)
    env.reset(seed=0)
    env.step(torque)
    assert env.k == 1


@pytest.mark.parametrize("torque", [None, 1 + 0j, np.array([1.0, 2.0]), np.array([300.0]),
                                    "300", math.nan])
def test_a_controller_that_returns_a_non_number_is_named(torque):
    from dcee_abs import simulate

    class Odd:
        name = "my-controller"

        def reset(self, context):
            pass

        def step(self, meas):
            return torque

        diagnostics = {}

    with pytest.raises(RuntimeError, match="controller 'my-controller' returned torque"):
        simulate(Odd(), "dry", 5.0)


@pytest.mark.parametrize("road,v0", [("5,1e-9,1,-1", 20.0), ("5,1.4,1e-300,-1", 20.0),
                                     ("0.01,1.4,0.001,-1", 200.0)])
def test_a_run_too_long_to_record_is_refused_with_its_length(road, v0):
    with pytest.raises(InputError, match="control periods"):
        BrakingEnv(road, v0)
    with pytest.raises(InputError, match="control periods"):
        BrakingEnv("dry", 20.0, t_max=1e5)
