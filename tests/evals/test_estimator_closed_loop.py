"""The RPF beside the oracle: state accuracy against the noise floor, robustness."""

import numpy as np
import pytest

from dcee_abs import SpeedSensors, make_controller, simulate
from dcee_abs.estimation import RegularizedParticleFilter


def _step13(surface, seed, n=1000):
    r = simulate(make_controller("oracle"), surface, 20.0, seed=seed,
                 observer=RegularizedParticleFilter(n=n), t_max=0.02)
    s = r.signals
    floor = max(abs(np.mean(s[y][:14] - s[x][:14])) / abs(s[x][13])
                for y, x in (("y_U", "U"), ("y_omega_front", "omega_front"),
                             ("y_omega_rear", "omega_rear")))
    return r.estimator["state_rel_error_step13"], floor


@pytest.mark.parametrize("surface", ["dry", "wet", "snow"])
def test_state_error_at_step_13_is_near_the_noise_floor(surface):
    """Floor: an estimator knowing the true dynamics, averaging the same 14 measurements."""
    err, floor = np.array([_step13(surface, seed) for seed in range(20)]).T
    assert np.median(err) < 2.0 * np.median(floor)
    assert np.all(err < 0.03)            # no seed lost: 3 % is 0.6 m/s at 20 m/s


class _DroppingSensors(SpeedSensors):
    """Loses every 7th measurement and corrupts every 11th wheel speed."""

    def measure(self, state, rng):
        y = super().measure(state, rng)
        self.k = getattr(self, "k", -1) + 1
        if self.k and self.k % 7 == 0:
            return np.full(3, np.nan)
        if self.k and self.k % 11 == 0:
            y[1] = np.inf
        return y


def test_missing_measurements_in_closed_loop():
    r = simulate(make_controller("oracle"), "wet", 10.0, seed=2, sensors=_DroppingSensors(),
                 observer=RegularizedParticleFilter(n=300))
    est = r.estimator
    n_steps = r.time.size
    assert est["missing"] == (n_steps - 1) // 7
    for name in ("est_U", "est_omega_f", "est_D"):
        assert np.all(np.isfinite(r[name]))
    assert abs(r["est_U"][-1] - r["U"][-1]) < 0.5
