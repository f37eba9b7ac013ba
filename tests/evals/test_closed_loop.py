"""Whole manoeuvres against the physical bound (SPEC 8) and the reference controllers."""

import numpy as np
import pytest

from dcee_abs import DRY, WET, DistanceSwitchRoad, TimeSwitchRoad, make_controller, simulate

_cache = {}


def run(controller, road, v0=20.0, seed=0):
    key = (controller, str(road), v0, seed)
    if key not in _cache:
        _cache[key] = simulate(make_controller(controller), road, v0, seed=seed)
    return _cache[key]


@pytest.mark.parametrize("surface", ["dry", "wet", "snow"])
def test_oracle_is_within_two_percent_of_the_bound(surface):
    m = run("oracle", surface).metrics
    assert m.stopped and m.wheel_lock_s == 0.0
    # The bound ignores rear-wheel spin-down and the suspension transient: a ratio
    # below 0.98 would mean the plant brakes harder than physics allows.
    assert 0.98 < m.distance_ratio <= 1.02
    assert m.friction_utilisation_mean > 0.98


@pytest.mark.parametrize("surface", ["dry", "wet"])
def test_oracle_holds_the_optimal_slip(surface):
    r = run("oracle", surface)
    settled = (r.time > 0.05) & (r["U"] > 2.0)
    kappa_opt = r["ctrl_kappa_ref"][settled]
    assert np.max(np.abs(r["kappa_front"][settled] - kappa_opt)) < 0.005


def test_no_abs_locks_on_dry_and_stops_longer():
    none, oracle = run("none", "dry").metrics, run("oracle", "dry").metrics
    assert none.wheel_lock_s > 0.8 * none.stop_time_s - 0.5   # locked nearly all the way
    assert none.peak_abs_slip > 0.98
    assert none.stop_distance_m > 1.2 * oracle.stop_distance_m


@pytest.mark.parametrize("road", [TimeSwitchRoad(DRY, WET, 0.5),
                                  DistanceSwitchRoad(DRY, WET, 9.0)], ids=["time", "distance"])
def test_oracle_on_a_changing_road(road):
    r = run("oracle", road)
    m = r.metrics
    # On a fixed road the oracle loses ~1.5 % to the bound (rear-wheel spin-down);
    # at the change the body pitches back and the front load undershoots its new
    # quasi-static value, which the bound ignores: allow 1 % more.
    assert m.wheel_lock_s == 0.0 and m.distance_ratio <= 1.03
    # The reference follows the surface under the front axle.
    assert r["ctrl_kappa_ref"][0] == pytest.approx(DRY.optimal_slip)
    assert r["ctrl_kappa_ref"][-1] == pytest.approx(WET.optimal_slip)


def test_distance_switch_reaches_the_rear_a_wheelbase_later():
    r = run("oracle", DistanceSwitchRoad(DRY, WET, 9.0))
    x_front = r["x"]
    front_wet = r["peak_front"] / r["Fz_front"] < 1.0
    rear_wet = r["peak_rear"] / r["Fz_rear"] < 1.0
    t_front = r.time[np.argmax(front_wet)]
    t_rear = r.time[np.argmax(rear_wet)]
    assert x_front[np.argmax(front_wet)] == pytest.approx(9.0, abs=0.03)
    assert x_front[np.argmax(rear_wet)] == pytest.approx(9.0 + 3.03, abs=0.03)
    assert t_rear > t_front
