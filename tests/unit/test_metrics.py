"""The analytic bound (SPEC 8) and run metrics."""

import numpy as np
import pytest

from dcee_abs import (DRY, SNOW, WET, DistanceSwitchRoad, TimeSwitchRoad, UniformRoad,
                      decel_bound, jaguar_xj, stopping_bound)
from dcee_abs.metrics import _integrated_bound

VEH = jaguar_xj()


def test_decel_bound_by_hand():
    # dry: a* = 1.3 * 9.81 * (1.575 / 3.03) / (1 - 1.3 * 0.4427 / 3.03)
    a = 1.3 * 9.81 * (1.575 / 3.03) / (1 - 1.3 * 0.4427 / 3.03)
    assert decel_bound(1.3, VEH) == pytest.approx(a, rel=1e-12)
    assert a == pytest.approx(8.184, abs=1e-3)


def test_uniform_bound_closed_form():
    b = stopping_bound(UniformRoad(DRY), 20.0, 0.5, VEH)
    a = decel_bound(1.3, VEH)
    assert b.distance == pytest.approx((400 - 0.25) / (2 * a))
    assert b.time == pytest.approx(19.5 / a)


def test_bound_orders_the_surfaces():
    d = [stopping_bound(UniformRoad(s), 20.0, 0.5, VEH).distance for s in (DRY, WET, SNOW)]
    assert d[0] < d[1] < d[2]


def test_time_switch_limits():
    dry = stopping_bound(UniformRoad(DRY), 20.0, 0.5, VEH)
    wet = stopping_bound(UniformRoad(WET), 20.0, 0.5, VEH)
    assert stopping_bound(TimeSwitchRoad(DRY, WET, 0.0), 20.0, 0.5, VEH).distance == \
        pytest.approx(wet.distance)
    assert stopping_bound(TimeSwitchRoad(DRY, WET, 10.0), 20.0, 0.5, VEH).distance == \
        pytest.approx(dry.distance)
    mid = stopping_bound(TimeSwitchRoad(DRY, WET, 0.5), 20.0, 0.5, VEH)
    assert dry.distance < mid.distance < wet.distance


@pytest.mark.parametrize("road", [TimeSwitchRoad(DRY, WET, 0.5), TimeSwitchRoad(WET, SNOW, 1.3),
                                  DistanceSwitchRoad(DRY, WET, 8.0),
                                  DistanceSwitchRoad(SNOW, DRY, 30.0)], ids=str)
def test_closed_forms_agree_with_integration(road):
    exact = stopping_bound(road, 25.0, 0.5, VEH)
    numeric = _integrated_bound(road, 25.0, 0.5, VEH)
    assert numeric.distance == pytest.approx(exact.distance, rel=2e-4)
    assert numeric.time == pytest.approx(exact.time, rel=2e-4)


def test_longest_run_of_locked_samples():
    from dcee_abs.metrics import longest_run
    assert longest_run(np.array([], dtype=bool)) == 0
    assert longest_run(np.array([False, False])) == 0
    assert longest_run(np.array([True, True, False, True, True, True, False])) == 3
    assert longest_run(np.array([True] * 5)) == 5


def test_no_abs_locks_longer_than_fmvss_allows_and_the_oracle_never():
    from dcee_abs import make_controller, simulate
    locked = simulate(make_controller("none"), "wet", 10.0, seed=0).metrics
    # The front wheels lock at once and slide down to 15 km/h at the sliding friction
    # mu(-1) with the front load transferred: (10 m/s - 15 km/h) / a_slide.
    a_slide = decel_bound(-float(WET.mu(-1.0)), VEH)
    assert locked.wheel_lock_longest_s == pytest.approx((10.0 - 15 / 3.6) / a_slide, rel=0.03)
    assert locked.wheel_lock_longest_s <= locked.wheel_lock_s
    assert simulate(make_controller("oracle"), "wet", 10.0, seed=0).metrics \
        .wheel_lock_longest_s == 0.0
