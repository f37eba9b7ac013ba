"""The Gymnasium environment dcee_abs/Braking-v0."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from dcee_abs.gym_env import ENV_ID, BrakingGymEnv  # noqa: E402


def test_check_env_passes_without_warnings():
    from gymnasium.utils.env_checker import check_env
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(BrakingGymEnv("wet", 5.0), skip_render_check=True)
    assert not [w for w in caught if "gymnasium" in str(w.filename) or "Box" in str(w.message)]


def test_registered_and_runs_a_policy_to_the_stop():
    env = gym.make(ENV_ID, road="dry->wet@0.3s", v0=8.0)
    obs, info = env.reset(seed=1)
    total, steps, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(np.array([0.35], dtype=np.float32))
        total, steps, done = total + reward, steps + 1, terminated or truncated
    assert terminated and info["stop_distance_m"] > 0 and -2 * steps <= total <= 0
    env.close()


def test_the_seed_alone_sets_every_draw():
    a, b = BrakingGymEnv("snow", 5.0), BrakingGymEnv("snow", 5.0)
    ya, yb = a.reset(seed=9)[0], b.reset(seed=9)[0]
    assert np.array_equal(ya, yb)
    for _ in range(20):
        assert np.array_equal(a.step([0.2])[0], b.step([0.2])[0])
    assert not np.array_equal(a.reset(seed=10)[0], b.reset(seed=9)[0])


def test_action_is_a_fraction_of_the_largest_torque():
    env = BrakingGymEnv("dry", 5.0)
    env.reset(seed=0)
    env.step([2.0])                          # clipped to 1
    assert env.braking.u_prev == env.braking.u_max
    env.step([-1.0])
    assert env.braking.u_prev == 0.0
