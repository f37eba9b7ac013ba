"""The sub-step study's measurement on one stop: clouds at every speed, sane errors."""

import numpy as np

from dcee_abs.experiments.substep_study import RATIOS, RULES, SPEEDS, _clouds, _closed_loop


def test_one_period_errors_on_the_filters_own_clouds():
    rows = _clouds(("dry", 0))
    assert [r["speed"] for r in rows] == list(SPEEDS)
    for r in rows:
        assert r["U"] <= r["speed"]
        (n1, e1), (n2, e2) = r[RATIOS[0]], r[RATIOS[1]]
        assert n2 <= n1                                   # longer steps: fewer of them
        assert np.all(np.isfinite(e1)) and np.all(np.isfinite(e2))
        assert e1.max() < 0.2                             # below the sensor's sd [m/s]
        # ratio 2 (the default's below 5 m/s since 0.9.23) on every particle below
        # 1 m/s; above, on all but the far tail (in version 0.3, at 5 m/s on seed 0, a particle
        # at slip 0.94, far from the data, was 0.44 m/s off with one sub-step)
        assert (e2.max() if r["speed"] <= 1.0 else np.quantile(e2, 0.99)) < 0.2


def test_closed_loop_row_of_the_default_rule():
    r = _closed_loop((next(name for name, _ in RULES if name.startswith("default")), "dry", 0))
    assert r["lock"] == 0.0 and 1.0 < r["ratio"] < 1.05 and 0.0 <= r["D_error"] < 0.05
