"""Road schedules in time and distance."""

import pytest

from dcee_abs import DRY, WET, DistanceSwitchRoad, InputError, TimeSwitchRoad, UniformRoad
from dcee_abs.road import as_road


def test_uniform():
    assert UniformRoad(DRY).surfaces_at(3.0, 10.0, 7.0) == (DRY, DRY)


def test_time_switch_both_axles_together():
    road = TimeSwitchRoad(DRY, WET, 0.5)
    assert road.surfaces_at(0.4999, 100, 97) == (DRY, DRY)
    assert road.surfaces_at(0.5, 0, -3) == (WET, WET)


def test_distance_switch_front_first_rear_a_wheelbase_later():
    road = DistanceSwitchRoad(DRY, WET, 5.0)
    assert road.surfaces_at(0, 4.99, 4.99 - 3.03) == (DRY, DRY)
    assert road.surfaces_at(0, 5.0, 5.0 - 3.03) == (WET, DRY)
    assert road.surfaces_at(0, 8.03, 5.0) == (WET, WET)


def test_negative_switch_rejected():
    with pytest.raises(InputError, match="-1"):
        TimeSwitchRoad(DRY, WET, -1.0)
    with pytest.raises(InputError, match="-2"):
        DistanceSwitchRoad(DRY, WET, -2.0)


def test_as_road():
    assert as_road("wet").surface == WET
    assert as_road(DRY).surface == DRY
    with pytest.raises(InputError):
        as_road(3.0)
