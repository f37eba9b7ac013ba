"""Surfaces: presets, user coefficients, validation, peaks."""

import math

import pytest

from dcee_abs import InputError, Surface, parse_surface
from dcee_abs.road import DRY


def test_presets_by_name():
    assert parse_surface("dry") is DRY
    assert parse_surface(" Wet ").name == "wet"
    assert parse_surface("snow").D == 0.3


def test_custom_surface():
    s = parse_surface("8,1.5,0.9,-1")
    assert s.coefficients == (8.0, 1.5, 0.9, -1.0)
    assert s.peak_friction == pytest.approx(0.9)
    assert -0.5 < s.optimal_slip < 0


@pytest.mark.parametrize("text,word", [
    ("ice", "unknown surface"), ("1,2,3", "unknown surface"), ("a,b,c,d", "not four numbers"),
    ("5,1.4,0,-1", "D=0"), ("5,1.4,-0.5,-1", "D=-0.5"), ("5,0,1,-1", "C=0"),
    ("-5,1.4,1,-1", "B=-5"), ("nan,1.4,1,-1", "B=nan"), ("5,1.4,1,inf", "E=inf"),
    ("5,2.5,1,-1", "C=2.5"), ("5,1.4,1,1.5", "E=1.5"),
])
def test_bad_surfaces_name_the_value(text, word):
    with pytest.raises(InputError, match=word.replace(".", r"\.").replace("(", r"\(")):
        parse_surface(text)


def test_no_interior_peak_for_C_below_one():
    s = Surface(10, 0.9, 0.8, 0.0)
    assert s.optimal_slip == -1.0
    assert s.peak_friction == pytest.approx(-float(s.mu(-1.0)))
    assert s.peak_friction < s.D


def test_peak_is_the_maximum_of_the_curve():
    import numpy as np
    s = Surface(12, 1.9, 1.1, 0.5)
    k = np.linspace(-1, 0, 100001)
    assert s.peak_friction == pytest.approx(-s.mu(k).min(), rel=1e-7)
    assert math.isclose(s.optimal_slip, k[np.argmin(s.mu(k))], abs_tol=1e-4)
