"""Quasi-static load transfer, written once in vehicle._kernels and used by the
estimator's model, the baselines' friction estimate and the physical bound."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcee_abs.control.signals import SpeedConditioner
from dcee_abs.metrics import decel_bound
from dcee_abs.vehicle import VehicleParams
from dcee_abs.vehicle._kernels import force_with_load_transfer, quasi_static_tyre_loads

CARS = [VehicleParams(), VehicleParams(x_G=0.2, h=0.6), VehicleParams(a=1.1, b=-1.9, x_G=-0.1)]


def loads(v, F_X):
    return quasi_static_tyre_loads(F_X, v.m * v.g, v.lever_front, v.lever_rear, v.h, 0.5 / v.L)


@pytest.mark.parametrize("v", CARS)
def test_static_loads_are_the_static_axle_shares(v):
    front, rear = loads(v, 0.0)
    assert (2 * front, 2 * rear) == pytest.approx(v.static_axle_loads, rel=1e-14)


@settings(max_examples=50, deadline=None)
@given(st.sampled_from(CARS), st.floats(-15000.0, 5000.0))
def test_vertical_and_pitch_equilibrium(v, F_X):
    """The loads carry the weight, and their moment about the CG balances h F_X."""
    front, rear = loads(v, F_X)
    assert 2 * (front + rear) == pytest.approx(v.m * v.g, rel=1e-12)
    # Moments about the CG (x positions a - x_G and b - x_G, road forces at height -h).
    moment = 2 * front * (v.a - v.x_G) + 2 * rear * (v.b - v.x_G) + F_X * v.h
    assert moment == pytest.approx(0.0, abs=1e-8 * v.m * v.g)


@settings(max_examples=50, deadline=None)
@given(st.sampled_from(CARS), st.floats(-1.3, 0.0), st.floats(-1.3, 0.0))
def test_total_force_is_consistent_with_its_own_load_transfer(v, mu_f, mu_r):
    F_X = force_with_load_transfer(mu_f, mu_r, v.m * v.g, v.lever_front, v.lever_rear, v.L, v.h)
    front, rear = loads(v, F_X)
    assert F_X == pytest.approx(2 * (mu_f * front + mu_r * rear), rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("v", CARS)
def test_bound_deceleration_is_the_front_only_solution(v):
    for mu in (0.1, 0.8, 1.3):
        a = decel_bound(mu, v)
        front, _ = loads(v, -v.m * a)
        assert v.m * a == pytest.approx(2 * mu * front, rel=1e-12)   # the front tyres at the peak


def test_baselines_friction_estimate_uses_the_same_load():
    """The conditioner's load of one front tyre is the quasi-static one at F_X = 2 F_x."""
    v = CARS[1]
    sc = SpeedConditioner(v, 1e-3)
    for Fx in (-100.0, -4000.0, 3000.0):
        assert sc._load(Fx) == loads(v, -2 * abs(Fx))[0]
