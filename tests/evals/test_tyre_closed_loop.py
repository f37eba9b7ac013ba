"""Closed loop on a .tir tyre (the plant evaluates it at each corner's load; the
filter and DCEE keep the paper's four-parameter curve: a real model mismatch)."""

from pathlib import Path

import pytest

from dcee_abs import make_controller, simulate

TIR = Path(__file__).parents[1] / "fixtures" / "tir" / "Sedan_Pac02Tire.tir"


@pytest.mark.slow
@pytest.mark.parametrize("scale", [1.0, 0.6])
@pytest.mark.parametrize("controller", ["oracle", "dcee", "csp", "bisection"])
def test_every_controller_stops_without_lock(controller, scale):
    r = simulate(make_controller(controller), f"tir:{TIR}*{scale}", 20.0, seed=0)
    m = r.metrics
    assert m.stopped and m.wheel_lock_s == 0.0 and m.distance_ratio > 1.0
    if controller in ("oracle", "dcee"):
        assert m.distance_ratio < 1.05


@pytest.mark.slow
def test_dcee_on_the_low_grip_tyre_within_five_percent():
    # the loaded front tyre's B is about 51 at LMUX 0.25, beyond the first prior's 21:
    # the low-friction prior (taken at low grip) reaches it (docs/tyres.md)
    r = simulate(make_controller("dcee"), f"tir:{TIR}*0.25", 20.0, seed=0)
    assert r.metrics.wheel_lock_s == 0.0 and r.metrics.distance_ratio < 1.05
    assert r["est_diag_low_friction"][-1] == 1.0


@pytest.mark.slow
def test_a_prior_reaching_the_stiff_tyre_brings_dcee_within_five_percent():
    from dcee_abs.control.dcee import DCEEController
    from dcee_abs.estimation import UniformPrior
    r = simulate(DCEEController(prior=UniformPrior(B=(4.0, 60.0)), low_friction_prior=False),
                 f"tir:{TIR}*0.25", 20.0, seed=0)
    assert r.metrics.wheel_lock_s == 0.0 and r.metrics.distance_ratio < 1.05
