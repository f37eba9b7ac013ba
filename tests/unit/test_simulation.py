"""The closed loop: result object, seeds, bad input, a misbehaving controller."""

import math

import numpy as np
import pytest

from dcee_abs import InputError, make_controller, simulate
from dcee_abs.cli import RUN_JSON_KEYS
from dcee_abs.simulation import SIGNAL_UNITS


@pytest.fixture(scope="module")
def short_run():
    return simulate(make_controller("oracle"), "dry", 5.0, seed=4)


def test_result_series_and_metrics(short_run):
    r = short_run
    n = r.time.size
    assert n > 100 and all(v.shape == (n,) for v in r.signals.values())
    assert set(SIGNAL_UNITS) <= set(r.signals) and "ctrl_kappa_ref" in r.signals
    assert np.all(np.diff(r.time) > 0) and np.all(np.diff(r["x"]) >= 0)
    m = r.metrics
    assert m.stopped and 0 < m.stop_time_s < 2 and m.stop_distance_m > 0
    assert m.distance_ratio == pytest.approx(m.stop_distance_m / m.bound_distance_m)
    assert m.mean_decel_mps2 == pytest.approx((5.0 - 0.5) / m.stop_time_s)
    assert set(RUN_JSON_KEYS) <= set(r.summary())


def test_to_pandas_and_plot(short_run):
    frame = short_run.to_pandas()
    assert frame.index.name == "time" and "U" in frame and len(frame) == short_run.time.size
    axes = short_run.plot()
    assert len(axes) == 4 and axes[0].get_ylabel() == "speed [m/s]"


def test_one_seed_reproduces_a_run_bit_for_bit():
    a = simulate(make_controller("oracle"), "wet", 3.0, seed=11)
    b = simulate(make_controller("oracle"), "wet", 3.0, seed=11)
    c = simulate(make_controller("oracle"), "wet", 3.0, seed=12)
    assert np.array_equal(a["y_U"], b["y_U"]) and np.array_equal(a["x"], b["x"])
    assert not np.array_equal(a["y_U"], c["y_U"])


@pytest.mark.parametrize("v0", [0.0, -3.0, math.nan, math.inf])
def test_bad_initial_speed(v0):
    with pytest.raises(InputError, match="initial speed"):
        simulate(make_controller("none"), "dry", v0)


def test_nan_torque_is_caught_not_propagated():
    class Broken:
        name = "broken"
        needs_truth = False
        diagnostic_fields = ()
        diagnostics = {}

        def reset(self, context):
            pass

        def step(self, measurement):
            return float("nan") if measurement.k == 5 else 100.0

    with pytest.raises(RuntimeError, match="broken.*nan"):
        simulate(Broken(), "dry", 10.0)


def test_run_that_does_not_stop_reports_it():
    r = simulate(make_controller("none"), "dry", 20.0, t_max=0.2)
    assert not r.metrics.stopped
    assert r.metrics.stop_time_s is None and r.metrics.distance_ratio is None


def test_a_controller_may_be_given_by_its_registered_name():
    """``simulate("csp", ...)`` is ``simulate(make_controller("csp"), ...)`` to the bit; an
    unknown name or an object that is no controller is named in one line."""
    by_name = simulate("csp", "snow", 5.0, seed=2).metrics.stop_distance_m
    built = simulate(make_controller("csp"), "snow", 5.0, seed=2).metrics.stop_distance_m
    assert by_name == built
    with pytest.raises(InputError, match="'abs2000'"):
        simulate("abs2000", "dry", 5.0)
    with pytest.raises(InputError, match="42 is neither a controller"):
        simulate(42, "dry", 5.0)
