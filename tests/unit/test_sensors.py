"""Sensors: the paper's noise, seeded."""

import numpy as np

import pytest

from dcee_abs import SpeedSensors, make_controller, simulate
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


def test_a_toothed_ring_reads_a_steady_wheel_exactly_and_holds_between_edges():
    from dcee_abs.sensors import ToothedWheelSensors
    from dcee_abs.vehicle.plant import SevenDofPlant, StateIndex
    from dcee_abs.vehicle.params import VehicleParams
    plant = SevenDofPlant(VehicleParams(), "dry")
    state = plant.initial_state(2.0)                   # 2 m/s: omega about 6.3 rad/s
    omega = 0.5 * (state[StateIndex.OMEGA_1] + state[StateIndex.OMEGA_2])
    s = ToothedWheelSensors(teeth=48, body=SpeedSensors(variance=(0.0, 0.0, 0.0)))
    s.reset(1e-3)
    rng = np.random.default_rng(0)
    readings = np.array([s.measure(state, rng)[1] for _ in range(200)])
    gap = 2 * np.pi / 48 / omega                        # about 21 ms between edges
    assert np.allclose(readings, omega, rtol=1e-9)      # rolling before: exact from the start
    changes = np.count_nonzero(np.diff(readings))
    assert changes <= 200e-3 / gap + 1                  # held between edges


def test_a_toothed_ring_lags_a_decelerating_wheel_by_half_a_tooth():
    from dcee_abs.sensors import ToothedWheelSensors
    s = ToothedWheelSensors(teeth=48, body=SpeedSensors(variance=(0.0, 0.0, 0.0)))
    s.reset(1e-3)
    rng = np.random.default_rng(0)
    state = np.zeros(11)
    from dcee_abs.vehicle.plant import StateIndex
    w0, a = 60.0, -100.0                                 # rad/s, rad/s^2
    out = []
    for k in range(300):
        w = w0 + a * k * 1e-3
        state[[StateIndex.OMEGA_1, StateIndex.OMEGA_2, StateIndex.OMEGA_3,
               StateIndex.OMEGA_4]] = w
        out.append((w, s.measure(state, rng)[1]))
    w_true, reading = np.array(out).T
    late = slice(100, 300)
    # the reading is the mean speed over the last tooth interval, held until the next
    # edge: it lags the wheel by half an interval just after an edge, by up to one and a
    # half intervals (plus the period it is sampled in) just before the next
    lag = (reading[late] - w_true[late]) / -a
    interval = 2 * np.pi / 48 / w_true[late]
    assert np.all(lag > 0.5 * interval - 1e-9) and np.all(lag < 1.5 * interval + 1e-3)
    assert np.mean(lag / interval) == pytest.approx(1.0, abs=0.15)


def test_toothed_rings_brake_in_closed_loop():
    from dcee_abs.sensors import ToothedWheelSensors
    r = simulate(make_controller("bisection"), "dry", 10.0, seed=0, sensors=ToothedWheelSensors())
    assert r.metrics.stopped



def _ring_run(omegas, teeth=48, dt=1e-3):
    """A wheel-speed history [rad/s] through a ring: ``(omega, reading)`` per period."""
    from dcee_abs.sensors import ToothedWheelSensors
    from dcee_abs.vehicle.plant import StateIndex
    ring = ToothedWheelSensors(teeth=teeth, body=SpeedSensors(variance=(0.0, 0.0, 0.0)))
    ring.reset(dt)
    state, rng, out = np.zeros(11), np.random.default_rng(0), []
    for w in omegas:
        state[[StateIndex.OMEGA_1, StateIndex.OMEGA_2, StateIndex.OMEGA_3,
               StateIndex.OMEGA_4]] = w
        out.append((w, ring.measure(state, rng)[1]))
    return np.array(out).T


def test_a_ring_reading_of_a_locking_wheel_is_one_tooth_over_the_time_since_the_edge():
    """A wheel braked from 40 rad/s to a stand at -400 rad/s^2 (stands from 0.1 s): the
    reading never falls below the truth (a decelerating wheel's mean over the last
    interval is above its speed now, and the overdue bound is an upper bound), and it
    is one tooth over the time since the last edge, not the old speed held."""
    dt = 1e-3
    t = np.arange(700) * dt
    w, reading = _ring_run(np.maximum(40.0 - 400.0 * t, 0.0))
    seen = np.isfinite(reading)
    assert np.all(reading[seen] >= w[seen] - 1e-9)
    pitch = 2 * np.pi / 48
    stand = (t > 0.2) & (reading > 0.0)
    assert np.all(reading[stand] <= pitch / (t[stand] - 0.1) + 1e-9)
    assert np.all(reading[stand] >= pitch / (t[stand] + dt))     # the last edge was after 0
    assert stand.sum() > 300                                      # until the 0.5 s timeout
    assert reading[-1] == 0.0                                     # past the 0.5 s timeout


def test_a_ring_reading_is_less_sure_the_older_it_is_and_never_below_zero():
    from dcee_abs.control.signals import RingReadingVariance

    def fresh(speed):
        return RingReadingVariance(48, 1e-3, 0.5).variance(0.0, speed)

    var = [fresh(w) for w in (80.0, 40.0, 10.0)]
    assert 0.5 < var[0] < var[1] < var[2]                    # slower wheel, older reading
    age = 2 * np.pi / 48 / 40.0 + 0.5e-3                     # closed form at 40 rad/s
    assert var[1] == pytest.approx(0.5 + (100.0 * age) ** 2, rel=1e-12)
    assert fresh(0.3) == pytest.approx(0.5 + 0.3 ** 2, rel=1e-12)   # a locking wheel's bound
    assert fresh(0.0) == 0.5 and np.isnan(fresh(np.nan))
    # a wheel swinging at 1000 rad/s^2 (a torque step): its readings say so
    ring = RingReadingVariance(48, 1e-3, 0.5)
    ring.variance(0.000, 40.0)
    swung = ring.variance(0.003, 37.0)
    age = 2 * np.pi / 48 / 37.0 + 0.5e-3
    assert swung == pytest.approx(0.5 + (1000.0 * age) ** 2, rel=1e-9)
    with pytest.raises(ValueError, match="alpha"):
        RingReadingVariance(48, 1e-3, 0.5, alpha=-1.0)


def test_a_ring_reading_carried_to_now_follows_a_steadily_braked_wheel():
    """A wheel decelerating at a constant 300 rad/s^2 from 60 rad/s: a ring's reading
    is the mean over the last tooth interval (for a linear speed, the speed at its
    middle), held until the next edge, so it is half an interval to one and a half
    behind; carried to now by its age and the slope of the last two readings it is
    several times closer.  The slope is rough (the period rounds the time between two
    readings, and an overdue bound is taken for a mean), so below 40 rad/s single
    periods are further off than the reading: the median, not the worst, is closer."""
    from dcee_abs.control.signals import RingReadingVariance
    dt, a = 1e-3, 300.0
    t = np.arange(150) * dt
    w, reading = _ring_run(60.0 - a * t)
    ring = RingReadingVariance(48, dt, 0.5)
    now = []
    for tk, x in zip(t, reading):
        ring.variance(tk, x)
        now.append(ring.extrapolated(tk, x))
    err_now, err_raw = np.abs(np.array(now) - w), np.abs(reading - w)
    fast = (w > 40.0) & (t > 0.01)
    assert np.mean(err_now[fast]) < 0.3 * np.mean(err_raw[fast])
    assert np.max(err_now[fast]) < np.max(err_raw[fast])
    slow = (w <= 40.0)
    assert np.median(err_now[slow]) < 0.3 * np.median(err_raw[slow])


def test_a_ring_reading_is_carried_at_most_one_interval_and_never_below_zero():
    from dcee_abs.control.signals import RingReadingVariance
    dt, pitch = 1e-3, 2 * np.pi / 48
    ring = RingReadingVariance(48, dt, 0.5)
    ring.variance(0.000, 40.0)
    ring.variance(0.002, 38.0)                       # slope -1000 rad/s^2
    fresh = 38.0 - 1000.0 * (0.5 * pitch / 38.0 + 0.5 * dt)
    assert ring.extrapolated(0.002, 38.0) == pytest.approx(fresh)
    held = 0.050                                     # a reading held 48 ms: a fault, not age
    ring.variance(held, 38.0)
    assert ring.extrapolated(held, 38.0) == pytest.approx(38.0 - 1000.0 * (pitch / 38.0 + dt))
    ring.variance(0.060, 0.4)                        # a wheel near a stand, falling fast
    assert ring.extrapolated(0.060, 0.4) == 0.0
    assert np.isnan(ring.extrapolated(0.061, np.nan)) and ring.extrapolated(0.062, 0.0) == 0.0
