"""The road grammar: one parser for the command line, campaigns and the library."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcee_abs import DRY, SNOW, WET, InputError
from dcee_abs.metrics import _integrated_bound, stopping_bound
from dcee_abs.road import (ChangingRoad, DistanceSwitchRoad, TimeSwitchRoad, UniformRoad,
                           parse_road)
from dcee_abs.vehicle import SevenDofPlant, VehicleParams

VEH = VehicleParams()


@pytest.mark.parametrize("text,expected", [
    ("dry", UniformRoad(DRY)),
    (" Snow ", UniformRoad(SNOW)),
    ("dry->wet@0.5s", TimeSwitchRoad(DRY, WET, 0.5)),
    ("dry -> WET @ 9m", DistanceSwitchRoad(DRY, WET, 9.0)),
    ("dry->wet@0.5s->snow@1.5s", ChangingRoad((DRY, WET, SNOW), (0.5, 1.5), "s")),
    ("snow->dry@0m->wet@20m", ChangingRoad((SNOW, DRY, WET), (0.0, 20.0), "m")),
])
def test_parses_every_form(text, expected):
    road = parse_road(text)
    assert road == expected
    assert parse_road(road.name) == road           # the name is the road's text


def test_custom_surfaces_in_a_chain():
    road = parse_road("8,1.5,0.9,-1->0.3e1,1.2,0.2,0.5@2.5s")
    assert [s.coefficients for s in road.surfaces] == [(8, 1.5, 0.9, -1), (3, 1.2, 0.2, 0.5)]
    assert road.changes == (2.5,) and road.unit == "s"


@pytest.mark.parametrize("text,needle", [
    ("ice", "unknown surface 'ice'"),
    ("1,2", "unknown surface '1,2'"),
    ("5,1.4,0,-1", "D=0"),
    ("dry->wet", "'wet' needs SURFACE@<number>s"),
    ("dry->wet@0.5", "needs a unit"),
    ("dry->wet@0.5h", "needs a unit"),
    ("dry->wet@xs", "'x' is not a number"),
    ("dry->wet@-1s", "switch time '-1s'"),
    ("dry->wet@nanm", "switch distance 'nanm'"),
    ("dry->wet@infs", "finite"),
    ("dry->wet@1s->snow@1s", "after the one before"),
    ("dry->wet@2s->snow@1s", "after the one before"),
    ("dry->wet@1s->snow@20m", "all in time (s) or all in distance (m)"),
    ("dry->ice@1s", "'ice'"),
    ("->wet@1s", "unknown surface ''"),
    ("", "unknown surface ''"),
])
def test_rejects_with_a_message_naming_the_part(text, needle):
    with pytest.raises(InputError, match=None) as err:
        parse_road(text)
    assert needle in str(err.value)


def test_not_a_string():
    with pytest.raises(InputError, match="must be a string"):
        parse_road(3.0)


def test_chain_looks_up_surfaces_in_time_and_per_axle_in_distance():
    road = parse_road("dry->wet@0.5s->snow@1.5s")
    assert road.surfaces_at(0.49, 0, 0) == (DRY, DRY)
    assert road.surfaces_at(0.5, 0, 0) == (WET, WET)
    assert road.surfaces_at(1.5, 0, 0) == (SNOW, SNOW)
    road = parse_road("dry->wet@5m->snow@10m")
    assert road.surfaces_at(0, 5.0, 1.97) == (WET, DRY)
    assert road.surfaces_at(0, 12.0, 8.97) == (SNOW, WET)


texts = st.sampled_from(["dry", "wet", "snow", "5,1.4,0.9,-1", "12,1.9,0.1,0.9"])


@settings(max_examples=60, deadline=None)
@given(st.lists(texts, min_size=1, max_size=5),
       st.lists(st.floats(0.0, 100.0, allow_nan=False), min_size=4, max_size=4, unique=True),
       st.sampled_from("sm"))
def test_any_valid_chain_round_trips(names, at, unit):
    at = sorted(at)[:len(names) - 1]
    text = names[0] + "".join(f"->{n}@{a!r}{unit}" for n, a in zip(names[1:], at))
    road = parse_road(text)
    assert len(road.surfaces) == len(names) and road.changes == tuple(at)
    assert parse_road(road.name).surfaces == road.surfaces


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet="drywetsnow0123456789.,-+>@smeE ", max_size=30))
def test_any_text_parses_or_says_why(text):
    try:
        road = parse_road(text)
    except InputError as exc:
        assert str(exc) and "\n" not in str(exc)
    else:
        assert road.surfaces


@pytest.mark.parametrize("text", ["dry->wet@0.5s->snow@1.5s", "snow->dry@1s->wet@1.8s",
                                  "dry->wet@5m->snow@12m", "wet->dry@0.3s->snow@9s"])
def test_chain_bound_matches_stepwise_integration(text):
    road = parse_road(text)

    class Opaque:                       # the same road, seen only through surfaces_at
        def surfaces_at(self, t, x_front, x_rear):
            return road.surfaces_at(t, x_front, x_rear)

    closed = stopping_bound(road, 20.0, 0.5, VEH)
    stepped = _integrated_bound(Opaque(), 20.0, 0.5, VEH, h=1e-5)
    assert closed.distance == pytest.approx(stepped.distance, rel=1e-4)
    assert closed.time == pytest.approx(stepped.time, rel=1e-4)


def test_changes_after_the_stop_leave_the_bound_alone():
    assert stopping_bound(parse_road("dry->snow@30s->wet@40s"), 20.0, 0.5, VEH) == \
        stopping_bound(UniformRoad(DRY), 20.0, 0.5, VEH)


@pytest.mark.parametrize("text", ["dry->wet@0.004s->snow@0.0075s", "dry->wet@0.05m->snow@0.1m"])
def test_plant_reads_a_chain_as_its_surfaces_at(text):
    """The compiled plant's table of a chain moves the car exactly as surfaces_at does."""
    road = parse_road(text)

    class Opaque:
        def surfaces_at(self, t, x_front, x_rear):
            return road.surfaces_at(t, x_front, x_rear)

    fast, slow = SevenDofPlant(VEH, road), SevenDofPlant(VEH, Opaque())
    a = b = fast.initial_state(20.0)
    for k in range(12):
        a = fast.step(k * 1e-3, a, 1500.0, 1e-3)
        b = slow.step(k * 1e-3, b, 1500.0, 1e-3)
    assert np.array_equal(a, b)
    assert math.isfinite(a[3])
