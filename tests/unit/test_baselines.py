"""Baselines: the speed filters, the friction estimate, CSP and Bisection."""

import math

import numpy as np
import pytest

from dcee_abs import Surface, make_controller, simulate
from dcee_abs.control.signals import LowPassFilter, SpeedConditioner
from dcee_abs.road import DRY, UniformRoad
from dcee_abs.sensors import SpeedSensors
from dcee_abs.vehicle import SevenDofPlant, jaguar_xj

VEH = jaguar_xj()


def test_low_pass_step_response_is_the_closed_form():
    lp = LowPassFilter(20.0, 1e-3)
    lp.reset(0.0)
    ys = [lp.filter(1.0) for _ in range(50)]
    alpha = 1 - math.exp(-2 * math.pi * 20 * 1e-3)
    assert np.allclose(ys, 1 - (1 - alpha) ** np.arange(1, 51))
    # After one time constant, 1 - 1/e.
    lp.reset(0.0)
    tau_steps = round(1 / (2 * math.pi * 20) / 1e-3)
    y = [lp.filter(1.0) for _ in range(tau_steps)][-1]
    assert y == pytest.approx(1 - math.exp(-tau_steps * 1e-3 * 2 * math.pi * 20), rel=1e-12)


@pytest.mark.parametrize("fc", [20.0, 100.0])
def test_low_pass_gain_at_its_corner(fc):
    lp = LowPassFilter(fc, 1e-4)          # well sampled: the discrete filter ~ the analogue
    t = np.arange(0, 1.0, 1e-4)
    y = np.array([lp.filter(math.sin(2 * math.pi * fc * ti)) for ti in t])
    amp = np.abs(y[len(y) // 2:]).max()
    assert amp == pytest.approx(1 / math.sqrt(2), rel=0.02)


def test_friction_estimate_from_the_wheel_equation():
    """Noise-free measurements, steady braking: mu-hat is the true front friction."""
    plant = SevenDofPlant(VEH, UniformRoad(DRY))
    s = plant.initial_state(40.0)
    sc = SpeedConditioner(VEH, 1e-3)
    u = 1500.0
    for k in range(3000):                       # the pitch transient has settled by 3 s
        sc.update(SpeedSensors.true_output(s), u if k else 0.0)
        s = plant.step(k * 1e-3, s, u, 1e-3)
    out = plant.evaluate(3.0, s, u)
    mu_true = -out.Fx[0] / out.Fz[0]
    # Left: the quasi-static load against the plant's (0.5 %, see test_plant), rear tyres.
    assert sc.mu == pytest.approx(mu_true, rel=0.02)
    assert sc.kappa == pytest.approx(out.kappa[0], abs=0.002)


def test_csp_finds_the_dry_optimum_on_average():
    r = simulate(make_controller("csp"), "dry", 20.0, seed=0)
    lam = r["ctrl_lam_hat"][r.time > 0.5]
    assert abs(lam.mean() - 0.15) < 0.03
    assert r.metrics.wheel_lock_s == 0.0


@pytest.mark.parametrize("surface", ["dry", "wet"])
def test_bisection_converges_inside_the_bracket_without_restarts(surface):
    """It converges; where to is measured, not asserted (on wet it lands at 0.15 for a
    peak at 0.104: see the module docstring)."""
    r = simulate(make_controller("bisection"), surface, 20.0, seed=0)
    a, b = r["ctrl_a"][-1], r["ctrl_b"][-1]
    assert b - a < 0.001 + 1e-12
    assert 0.1 <= a <= b <= 0.2
    assert r["ctrl_restarts"][-1] == 0 and r.metrics.wheel_lock_s == 0.0


def test_bisection_holds_the_bracket_edge_when_the_peak_is_outside():
    wide = Surface(4.0, 1.5, 1.0, -1.0)
    assert wide.optimal_slip < -0.22                     # peak beyond the bracket's 0.2
    r = simulate(make_controller("bisection"), wide, 20.0, seed=0)
    assert r["ctrl_a"][-1] > 0.19 and r["ctrl_b"][-1] == pytest.approx(0.2)


@pytest.mark.parametrize("name,kw,needle", [
    ("csp", {"amplitude": 0}, "amplitude"), ("csp", {"lam0": 1.5}, "lam0"),
    ("bisection", {"bracket": (0.3, 0.2)}, "bracket"),
    ("bisection", {"tolerance": 0.5}, "tolerance")])
def test_bad_baseline_settings(name, kw, needle):
    from dcee_abs import InputError
    with pytest.raises(InputError, match=needle):
        make_controller(name, **kw)
