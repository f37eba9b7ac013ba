"""The lock guard: release before lock, a floor, a fallback when the controller stalls."""

import numpy as np
import pytest

from dcee_abs import make_controller, simulate
from dcee_abs.control.base import ControlContext, Measurement
from dcee_abs.control.safety import LockGuard
from dcee_abs.vehicle import VehicleParams

VEH = VehicleParams()


def guard():
    g = LockGuard()
    g.reset(ControlContext(VEH, 1e-3, 3000.0, np.random.default_rng(0)))
    return g


def meas(k, U, slip, u_prev):
    omega = U * (1 + slip) / VEH.R
    return Measurement(k, k * 1e-3, np.array([U, omega, U / VEH.R]), u_prev)


def test_a_wheel_going_to_lock_is_released_and_then_held_below_its_torque():
    g = guard()
    for k in range(60):                        # settle the filters at slip -0.05
        g.apply(meas(k, 20.0, -0.05, 1500.0), 1500.0)
    u = 2000.0
    for k in range(60, 120):                   # the slip runs away past 0.3
        u = g.apply(meas(k, 20.0, -0.6, 2000.0), 2500.0)
    assert g.diagnostics["guard_release"] == 1.0 and u <= 0.5 * 2000.0
    for k in range(120, 200):                  # recovered: DCEE asks for a lot again
        u = g.apply(meas(k, 20.0, -0.05, 500.0), 2900.0)
    assert g.diagnostics["guard_release"] == 0.0 and u <= 0.9 * 2000.0 + 1e-9


def test_the_floor_and_the_fallback_keep_braking():
    g = guard()
    floor = VEH.R * 0.03 * VEH.static_axle_loads[0] / 2
    u = [g.apply(meas(k, 10.0, -0.02, 0.0), 0.0) for k in range(400)]
    assert min(u) >= floor - 1e-9
    assert g.diagnostics["guard_fallback"] == 1.0 and u[-1] > floor  # stalled: slip law


def test_dcee_with_the_guard_never_locks_on_ice():
    from dcee_abs.control.dcee import DCEEController
    off = simulate(DCEEController(), "12,1.5,0.1,0.5", 8.0, seed=0).metrics
    on = simulate(DCEEController(guard=True), "12,1.5,0.1,0.5", 8.0, seed=0).metrics
    assert on.stopped and on.wheel_lock_longest_s <= 0.1
    assert on.wheel_lock_longest_s <= off.wheel_lock_longest_s


@pytest.mark.parametrize("kw", [{"slip_release": 0.1, "slip_recover": 0.2},
                                {"release_factor": 1.5}, {"fallback_slip": 0.1}])
def test_bad_settings(kw):
    with pytest.raises(ValueError):
        LockGuard(**kw)
