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


# --- the brake's bound: the analytic bound with the torque's ramp (SPEC 12) -------------

def _ramp_closed_form(road, v0, v_stop, brake):
    """One surface: the force rises linearly over T*/rate after the dead time, then a*."""
    a = decel_bound(road.surface.peak_friction, VEH)
    T_star = a * VEH.R * VEH.m / 2.0                    # each front brake's torque at a*
    ramp = T_star / brake.rate
    t1 = brake.dead + ramp
    x1 = v0 * t1 - a * ramp ** 2 / 6.0                  # the integral of a linear decel
    v1 = v0 - a * ramp / 2.0
    return x1 + (v1 ** 2 - v_stop ** 2) / (2.0 * a)


@pytest.mark.parametrize("surface", [DRY, WET, SNOW])
@pytest.mark.parametrize("brake", ["hydraulic", "hydraulic:rate=10000,dead=0.005"])
def test_the_brake_bound_is_the_closed_form_ramp_then_the_peak(surface, brake):
    from dcee_abs.metrics import brake_bound
    from dcee_abs.vehicle.actuator import parse_actuator
    road = UniformRoad(surface)
    got = brake_bound(road, 20.0, 0.5, VEH, brake)
    assert got.distance == pytest.approx(_ramp_closed_form(road, 20.0, 0.5,
                                                           parse_actuator(brake)), rel=1e-6)


def test_the_brake_bound_limits():
    from dcee_abs.metrics import brake_bound
    road = UniformRoad(DRY)
    ideal = stopping_bound(road, 20.0, 0.5, VEH)
    assert brake_bound(road, 20.0, 0.5, VEH, "ideal") == ideal
    # a brake as fast as one wants is the ideal bound; dead time costs v0 x dead
    fast = brake_bound(road, 20.0, 0.5, VEH, "hydraulic:dead=0,rate=1e9")
    assert fast.distance == pytest.approx(ideal.distance, rel=1e-4)
    late = brake_bound(road, 20.0, 0.5, VEH, "hydraulic:dead=0.05,rate=1e9")
    assert late.distance - ideal.distance == pytest.approx(20.0 * 0.05, rel=1e-3)
    # slower brakes, longer bounds
    d = [brake_bound(road, 20.0, 0.5, VEH, f"hydraulic:rate={r}").distance
         for r in (60000, 30000, 10000)]
    assert ideal.distance < d[0] < d[1] < d[2]


def _linear_decel_segments(v0, v_stop, segments, a_last):
    """Distance of a stop whose deceleration is linear in time on each ``(a0, a1,
    duration)`` segment and ``a_last`` after them (the segments end before the stop)."""
    x, v = 0.0, v0
    for a0, a1, span in segments:
        x += v * span - a0 * span ** 2 / 2.0 - (a1 - a0) * span ** 2 / 6.0
        v -= (a0 + a1) * span / 2.0
    return x + (v ** 2 - v_stop ** 2) / (2.0 * a_last)


def test_the_brake_bound_climbs_after_a_change_to_more_grip():
    from dcee_abs.metrics import brake_bound
    from dcee_abs.vehicle.actuator import HydraulicBrake
    brake = HydraulicBrake()
    a_snow = decel_bound(SNOW.peak_friction, VEH)
    a_dry = decel_bound(DRY.peak_friction, VEH)
    per_torque = 2.0 / (VEH.R * VEH.m)           # deceleration per N m of each front brake
    ramp = a_snow / per_torque / brake.rate       # the start's ramp to snow's peak [s]
    climb = (a_dry - a_snow) / per_torque / brake.rate   # snow's torque to dry's at 1 s
    # snow to dry at 1 s: dead time, the ramp, snow, the climb, dry (by hand)
    up = _linear_decel_segments(20.0, 0.5, [(0.0, 0.0, brake.dead), (0.0, a_snow, ramp),
                                            (a_snow, a_snow, 1.0 - brake.dead - ramp),
                                            (a_snow, a_dry, climb)], a_dry)
    got = brake_bound(TimeSwitchRoad(SNOW, DRY, 1.0), 20.0, 0.5, VEH, brake).distance
    assert got == pytest.approx(up, rel=1e-5)
    # dry to snow at 1 s: the torque follows the peak down at once (no cost but the start)
    down = _linear_decel_segments(20.0, 0.5, [(0.0, 0.0, brake.dead),
                                              (0.0, a_dry, a_dry / per_torque / brake.rate),
                                              (a_dry, a_dry, 1.0 - brake.dead
                                               - a_dry / per_torque / brake.rate)], a_snow)
    got = brake_bound(TimeSwitchRoad(DRY, SNOW, 1.0), 20.0, 0.5, VEH, brake).distance
    assert got == pytest.approx(down, rel=1e-5)
