"""DCEE in closed loop against the bound and the paper's claims (SPEC 6, issue 4).

The default suite runs one dry stop; ``pytest -m slow`` runs every surface,
the changing roads and the speed sweep over several seeds.
"""

import pytest

from dcee_abs import DRY, WET, DistanceSwitchRoad, TimeSwitchRoad, make_controller, simulate
from dcee_abs.metrics import friction_tracking_error

MPH = 0.44704


def _run(road, v0=20.0, seed=0):
    return simulate(make_controller("dcee"), road, v0, seed=seed)


def test_dcee_dry_stop_no_lock_within_five_percent():
    m = _run("dry").metrics
    assert m.stopped and m.wheel_lock_s == 0.0
    assert m.distance_ratio <= 1.05


@pytest.mark.slow
@pytest.mark.parametrize("surface", ["dry", "wet", "snow"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dcee_fixed_surfaces(surface, seed):
    r = _run(surface, seed=seed)
    assert r.metrics.wheel_lock_s == 0.0 and r.metrics.distance_ratio <= 1.05
    # With DCEE's excitation the peak is identifiable (beside the oracle it is not).
    assert r.estimator["D_rel_error_final"] <= 0.05


@pytest.mark.slow
@pytest.mark.parametrize("road", [TimeSwitchRoad(DRY, WET, 0.5), DistanceSwitchRoad(DRY, WET, 9.0)],
                         ids=["time", "distance"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dcee_dry_to_wet_no_lock_and_tracks_the_peak(road, seed):
    r = _run(road, seed=seed)
    assert r.metrics.wheel_lock_s == 0.0
    assert friction_tracking_error(r.signals) <= 0.02          # the paper's steady-state claim


@pytest.mark.slow
@pytest.mark.parametrize("road", [TimeSwitchRoad(DRY, WET, 0.5), DistanceSwitchRoad(DRY, WET, 9.0)],
                         ids=["time", "distance"])
def test_dcee_dry_to_wet_within_five_percent(road):
    assert max(_run(road, seed=s).metrics.distance_ratio for s in range(4)) <= 1.05


@pytest.mark.slow
@pytest.mark.parametrize("mph", range(10, 101, 10))
def test_dcee_speed_sweep_never_locks(mph):
    m = _run("dry", v0=mph * MPH).metrics
    assert m.stopped and m.wheel_lock_s == 0.0


def test_dcee_told_the_hydraulic_preset_brakes_dry_within_ten_percent():
    """The brake's lag in the prediction (``brake_horizon``): with one period DCEE
    stopped at 1.22 of the bound on dry (two seeds, 0.9.4), every candidate looking
    alike one period after a command that had barely moved the brake."""
    m = simulate(make_controller("dcee"), "dry", 20.0, seed=0, actuator="hydraulic").metrics
    assert m.stopped and m.wheel_lock_longest_s <= 0.1
    assert m.distance_ratio <= 1.10
    off = simulate(make_controller("dcee", brake_horizon=False), "dry", 20.0, seed=0,
                   actuator="hydraulic").metrics
    assert off.distance_ratio > m.distance_ratio + 0.03
