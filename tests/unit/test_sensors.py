"""Sensors: the paper's noise, seeded."""

import numpy as np

from dcee_abs import SpeedSensors
from dcee_abs.road import DRY, UniformRoad
from dcee_abs.vehicle import SevenDofPlant, jaguar_xj


def test_noise_mean_and_variance():
    plant = SevenDofPlant(jaguar_xj(), UniformRoad(DRY))
    s = plant.initial_state(20.0)
    sensors = SpeedSensors()
    rng = np.random.default_rng(3)
    n = 40000
    y = np.array([sensors.measure(s, rng) for _ in range(n)])
    truth = sensors.true_output(s)
    var = np.array(sensors.variance)
    # Mean within 5 standard errors; variance within 5 standard errors (chi-square, 2 var^2/n).
    assert np.all(np.abs(y.mean(0) - truth) < 5 * np.sqrt(var / n))
    assert np.all(np.abs(y.var(0) - var) < 5 * var * np.sqrt(2 / n))
    assert abs(np.corrcoef(y.T)[0, 1]) < 5 / np.sqrt(n)


def test_same_generator_seed_same_noise():
    s = np.array([20.0, 0, 0, 20.0, 0, 0, 69, 69, 69, 69, 0])
    a = SpeedSensors().measure(s, np.random.default_rng(1))
    b = SpeedSensors().measure(s, np.random.default_rng(1))
    assert np.array_equal(a, b)
