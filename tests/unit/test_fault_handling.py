"""The sensor monitor and the braking fallback (control/fault_handling.py)."""

import math

import numpy as np
import pytest

from dcee_abs import simulate
from dcee_abs.control.base import ControlContext, Measurement
from dcee_abs.control.bisection import BisectionController
from dcee_abs.control.csp import CSPController
from dcee_abs.control.dcee import DCEEController
from dcee_abs.control.fault_handling import STATUS, FaultHandler, SensorMonitor
from dcee_abs.faults import FaultySensors
from dcee_abs.paper import SENSOR_NOISE_VARIANCE
from dcee_abs.sensors import SpeedSensors
from dcee_abs.vehicle._kernels import quasi_static_tyre_loads
from dcee_abs.vehicle.params import VehicleParams

VEH = VehicleParams()
DT = 1e-3
SIGMA = np.sqrt(SENSOR_NOISE_VARIANCE)


def context(wheel_sensor="gaussian"):
    return ControlContext(VEH, DT, VEH.brake_torque_max, np.random.default_rng(0),
                          wheel_sensor=wheel_sensor)


def true_speeds(t):
    """A car braking at 8 m/s^2 from 20 m/s; the front wheel's slip builds to 0.1
    in 50 ms and then swings by 0.03 at 8 Hz (an ABS at work); the rear rolls."""
    U = 20.0 - 8.0 * t
    slip = 0.1 * min(t / 0.05, 1.0) + (0.03 * math.sin(2 * math.pi * 8 * t) if t > 0.05 else 0.0)
    return np.array([U, U * (1.0 - slip) / VEH.R, U / VEH.R])


def stream(seed, T=2.0, spoil=None):
    """Noisy measurements [(t, y_true, y)] with ``spoil(t, y) -> y`` applied."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(int(T / DT)):
        t = k * DT
        x = true_speeds(t)
        y = x + rng.standard_normal(3) * SIGMA
        out.append((t, x, y if spoil is None else spoil(t, y.copy())))
    return out


def run_monitor(samples, wheel_sensor="gaussian"):
    m = SensorMonitor()
    m.reset(context(wheel_sensor))
    return m, [m.check(t, y) for t, _, y in samples]


@pytest.mark.parametrize("seed", range(4))
def test_clean_sensors_pass_untouched(seed):
    samples = stream(seed)
    m, outs = run_monitor(samples)
    assert m.status == ["ok", "ok", "ok"] and m.outliers == 0 and m.declared_at == math.inf
    for (_, _, y), out in zip(samples, outs):
        assert np.array_equal(out, y)            # to the bit


def declared_after(m, start):
    return m.declared_at - start


def test_stuck_front_wheel_is_declared_within_stuck_time():
    held = {}

    def stuck(t, y):
        if t >= 0.3:
            y[1] = held.setdefault("v", y[1])
        return y

    m, outs = run_monitor(stream(0, 0.6, stuck))
    assert m.status[1] == "stuck" and m.status[0] == m.status[2] == "ok"
    assert 0 < declared_after(m, 0.3) <= 0.025
    assert all(np.isnan(o[1]) for o in outs[330:])


def test_zero_front_wheel_never_reaches_the_controller():
    def zero(t, y):
        if t >= 0.3:
            y[1] = 0.0
        return y

    m, outs = run_monitor(stream(1, 0.6, zero))
    assert m.status[1] in ("stuck", "implausible")
    assert declared_after(m, 0.3) <= 0.025
    assert all(np.isnan(o[1]) for o in outs[300:])    # the zeros are outliers at once


def test_a_spike_is_dropped_and_counted_not_declared():
    """20 sigma: beyond what the wheel can do in a period (10 sigma is within it,
    and left to the filter's innovation gate)."""
    def spike(t, y):
        if abs(t - 0.4) < 1e-9:
            y[1] += 20 * SIGMA[1]
        return y

    m, outs = run_monitor(stream(2, 0.8, spike))
    assert m.outliers == 1 and np.isnan(outs[400][1])
    assert m.status == ["ok", "ok", "ok"]


@pytest.mark.parametrize("signal", [0, 1, 2])
@pytest.mark.parametrize("factor", [1.1, 0.9])
def test_a_bias_from_the_start_is_found_and_corrected(signal, factor):
    """At 20 m/s a 10 % bias is 2 m/s; the front wheel votes with its first reading
    only (0.2 m/s of noise), so a few draws miss it; none blames another signal."""
    def bias(t, y):
        y[signal] *= factor
        return y

    found = 0
    for seed in range(40):
        m, outs = run_monitor(stream(seed, 0.012, bias))
        assert [s for i, s in enumerate(m.status) if i != signal] == ["ok", "ok"]
        if m.status[signal] == "biased":
            found += 1
            assert m.declared_at < 0.010
            # (the front wheel's ratio rests on one reading: about 1 % standard deviation)
            assert m.scale[signal] == pytest.approx(1 / factor, rel=0.05 if signal == 1 else 0.02)
            assert abs(outs[-1][signal] / true_speeds(0.011)[signal] - 1) < 0.1
    assert found >= 36


def test_the_start_vote_blames_no_clean_sensor():
    for seed in range(200):
        m, _ = run_monitor(stream(100 + seed, 0.012))
        assert m.status == ["ok", "ok", "ok"]


def test_missing_readings_are_declared_while_they_last():
    def gap(t, y):
        if 0.3 <= t < 0.35:
            y[:] = np.nan
        return y

    m = SensorMonitor()
    m.reset(context())
    seen = []
    for t, _, y in stream(4, 0.6, gap):
        m.check(t, y)
        seen.append(tuple(m.status))
    assert seen[300 + 28] == ("ok", "ok", "ok") and seen[300 + 30] == ("missing",) * 3
    assert seen[-1] == ("ok", "ok", "ok")


@pytest.mark.parametrize("signal", [0, 2])
def test_a_bias_that_begins_later_is_put_on_the_signal_that_jumped(signal):
    def bias(t, y):
        if t >= 0.5:
            y[signal] *= 1.1
        return y

    m, _ = run_monitor(stream(5, 0.8, bias))
    assert m.status[signal] == "disagree"
    assert m.status[2 - signal] == "ok" and m.status[1] == "ok"
    assert declared_after(m, 0.5) < 0.1


def test_more_noise_than_the_data_sheet_is_measured():
    rng = np.random.default_rng(9)

    def noisy(t, y):
        y[1] += rng.standard_normal() * SIGMA[1] * 3.0          # variance x10
        return y

    m, _ = run_monitor(stream(6, 0.5, noisy))
    assert m.status[1] == "noisy" and m.status[0] == m.status[2] == "ok"
    assert 5 < m.noise_scale[1] < 20


def test_toothed_wheel_readings_may_hold():
    def held(t, y):
        y[1:] = np.round(y[1:] * 4) / 4                         # held in steps
        return y

    m, _ = run_monitor(stream(7, 0.5, held), wheel_sensor="toothed:teeth=48")
    assert m.status[1] == "ok" and m.status[2] == "ok"


def test_fallback_torque_closed_form():
    """The torque of friction mu: R mu F_zf, with F_zf from its own load transfer."""
    h = FaultHandler()
    h.reset(context())
    for mu in (0.05, 0.3, 0.9):
        Fz = VEH.static_axle_loads[0] / 2
        for _ in range(200):                                     # fixed point by hand
            Fz = quasi_static_tyre_loads(-2 * mu * Fz, VEH.m * VEH.g, VEH.lever_front,
                                         VEH.lever_rear, VEH.h, 0.5 / VEH.L)[0]
        assert h.torque_at(mu) == pytest.approx(VEH.R * mu * Fz, rel=1e-9)


def test_blind_handler_brakes_at_a_share_of_the_mean_torque():
    """Front wheel missing: after missing_time, 0.85 times the mean of the torques
    applied in the last 0.5 s it could still see."""
    h = FaultHandler()
    h.reset(context())
    y = true_speeds(0.0)
    seen, first = [], None
    for k in range(700):
        u_prev = 600 + 100 * math.sin(0.1 * k) if k < 600 else 0.0
        y_k = y + 0.01 * math.sin(k)
        if k >= 600:
            y_k[1] = np.nan
        h.check(Measurement(k, k * DT, y_k, u_prev))
        u = h.command(123.0)
        if h.diagnostics["fallback"] == 0.0:
            assert u == 123.0
            seen.append(u_prev)
        else:
            first = k if first is None else first
            assert u == pytest.approx(0.85 * np.mean(seen[-500:]), rel=1e-9)
    assert 600 + 28 <= first <= 600 + 30


@pytest.mark.parametrize("make", [DCEEController, CSPController, BisectionController])
def test_fault_handling_changes_nothing_on_clean_sensors(make):
    kw = {"particles": 300} if make is DCEEController else {}
    on = simulate(make(**kw), "snow", 20.0, seed=1, t_max=0.6)
    off = simulate(make(fault_handling=False, **kw), "snow", 20.0, seed=1, t_max=0.6)
    assert np.array_equal(on.signals["torque"], off.signals["torque"])
    assert on.signals["ctrl_fault_declared"].max() == 0.0


def test_dcee_keeps_braking_without_lock_when_the_front_wheel_is_lost():
    sensors = FaultySensors(SpeedSensors(), ["stuck:omega_f@0.3"])
    r = simulate(DCEEController(particles=500), "dry", 20.0, seed=0, sensors=sensors)
    s = r.signals
    assert r.metrics.stopped and r.metrics.wheel_lock_longest_s <= 0.1
    first = s["time"][np.argmax(s["ctrl_fault_omega_f"] == STATUS["stuck"])]
    assert 0.3 < first <= 0.4
    assert s["ctrl_fallback"][-1] == 1.0
    assert r.metrics.distance_ratio < 1.4
