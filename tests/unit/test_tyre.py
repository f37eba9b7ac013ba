"""Magic Formula (eq. 8) and slip ratio (eq. 9)."""

import numpy as np
import pytest

from dcee_abs.road import DRY, PRESETS, SNOW, WET, braking_slip, magic_formula, slip_ratio


@pytest.mark.parametrize("surface", PRESETS.values(), ids=PRESETS)
def test_zero_slip_gives_zero_friction(surface):
    assert surface.mu(0.0) == 0.0


@pytest.mark.parametrize("surface", PRESETS.values(), ids=PRESETS)
def test_friction_is_odd_and_negative_under_braking(surface):
    k = np.linspace(0.001, 1.0, 500)
    assert np.allclose(surface.mu(-k), -surface.mu(k), rtol=0, atol=1e-15)
    assert np.all(surface.mu(-k) < 0)


@pytest.mark.parametrize("surface", PRESETS.values(), ids=PRESETS)
def test_slope_at_origin_is_BCD(surface):
    h = 1e-7
    slope = (surface.mu(h) - surface.mu(-h)) / (2 * h)
    assert slope == pytest.approx(surface.B * surface.C * surface.D, rel=1e-6)


@pytest.mark.parametrize("surface,slip", [(DRY, -0.15), (WET, -0.104), (SNOW, -0.18)],
                         ids=["dry", "wet", "snow"])
def test_table2_optimal_slip_and_peak(surface, slip):
    assert surface.optimal_slip == pytest.approx(slip, abs=5e-4)
    # C >= 1: the peak friction equals D.
    assert surface.peak_friction == pytest.approx(surface.D, rel=1e-9)


def test_vectorised_with_leading_particle_axis():
    n = 7
    B = np.linspace(4, 21, n)[:, None]
    C = np.full((n, 1), 1.4)
    D = np.linspace(0.2, 1.6, n)[:, None]
    E = np.zeros((n, 1))
    kappa = np.linspace(-0.3, 0.0, 5)
    mu = magic_formula(kappa, B, C, D, E)
    assert mu.shape == (n, 5)
    for i in range(n):
        assert np.allclose(mu[i], magic_formula(kappa, B[i, 0], C[i, 0], D[i, 0], E[i, 0]))


def test_slip_ratio_free_rolling_locked_and_floor():
    R = 0.29
    assert slip_ratio(20 / R, 20.0, R) == pytest.approx(0.0, abs=1e-15)
    assert slip_ratio(0.0, 20.0, R) == -1.0
    # Below the floor the denominator is held at 0.5 m/s: finite, not -1/0.
    assert slip_ratio(0.0, 0.1, R) == pytest.approx(-0.1 / 0.5)
    assert np.isfinite(slip_ratio(0.0, 0.0, R))
    assert braking_slip(-0.15) == 0.15


@pytest.mark.parametrize("surface", PRESETS.values(), ids=PRESETS)
def test_slope_matches_finite_differences(surface):
    from dcee_abs.road import magic_formula_slope
    k = np.linspace(-0.6, 0.2, 81)
    h = 1e-6
    fd = (surface.mu(k + h) - surface.mu(k - h)) / (2 * h)
    exact = magic_formula_slope(k, *surface.coefficients)
    assert np.allclose(exact, fd, rtol=1e-6, atol=1e-6)
    assert magic_formula_slope(surface.optimal_slip, *surface.coefficients) == \
        pytest.approx(0.0, abs=1e-6)


def test_the_closed_form_peak_slip_is_where_a_fine_grid_finds_the_peak():
    """Against the largest friction on a grid of 400 001 slips, over the world's box
    (E up to 2, where phi folds back and the peak lies at 1 / sqrt(E - 1))."""
    from dcee_abs.road.tyre import magic_formula_peak_slip
    rng = np.random.default_rng(0)
    grid = np.linspace(1e-6, 1.0, 400001)
    for _ in range(100):
        B, C, D, E = rng.uniform(4, 30), rng.uniform(1.0, 2.0), rng.uniform(0.05, 1.6), \
            rng.uniform(-15, 2)
        ref = grid[np.argmax(-magic_formula(-grid, B, C, D, E))]
        assert abs(magic_formula_peak_slip(B, C, E) - ref) < 1e-5
    assert abs(magic_formula_peak_slip(*DRY.coefficients[:2], DRY.E) + DRY.optimal_slip) < 1e-6
    assert magic_formula_peak_slip(10.0, 0.9, 0.0) == 1.0       # C <= 1: no interior peak
    peak = magic_formula_peak_slip(*DRY.coefficients[:2], DRY.E)
    assert magic_formula_peak_slip(*DRY.coefficients[:2], DRY.E, limit=0.5 * peak) == 0.5 * peak
    assert abs(magic_formula_peak_slip(*DRY.coefficients[:2], DRY.E, limit=2 * peak)
               - peak) < 1e-9


# ---------------------------------------------------------------- the held peak
SHARP = (21.4613, 1.84502, -14.6381)     # a pointed world curve: peak slip 0.025


def _held_share_by_quadrature(B, C, E, sigma):
    """The same quantity computed independently: adaptive quadrature of the Gaussian
    average of eq. (8) on a fine grid of held slips, then the grid's best."""
    from scipy.integrate import quad
    from dcee_abs.road.tyre import magic_formula_peak_slip
    peak = magic_formula_peak_slip(B, C, E)

    def mean_mu(k):
        f = lambda e: (float(magic_formula(k + e, B, C, 1.0, E))
                       * np.exp(-0.5 * (e / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi)))
        return quad(f, -8 * sigma, 8 * sigma, points=[peak - k], limit=200)[0]

    ks = np.linspace(0.3 * peak, 1.2 * peak, 901)
    return max(mean_mu(k) for k in ks)


@pytest.mark.parametrize("curve", [DRY.coefficients[:2] + (DRY.E,), SNOW.coefficients[:2]
                                   + (SNOW.E,), SHARP], ids=["dry", "snow", "sharp"])
@pytest.mark.parametrize("sigma", [0.002, 0.01])
def test_the_held_peak_share_agrees_with_quadrature(curve, sigma):
    """Within 1e-3: the 7-point rule and the 91 held slips are coarse only where the
    error is 40 % of a pointed peak's slip (sharp, 0.01: 0.8406 against 0.8414)."""
    from dcee_abs.road.tyre import held_peak_share
    assert held_peak_share(*curve, sigma) == pytest.approx(
        _held_share_by_quadrature(*curve, sigma), abs=1e-3 if sigma > 0.005 else 2e-4)


def test_the_held_peak_share_is_one_without_error_and_falls_with_it():
    from dcee_abs.road.tyre import held_peak_share
    for curve in (DRY.coefficients[:2] + (DRY.E,), SHARP):
        assert held_peak_share(*curve, 0.0) == 1.0
        shares = [held_peak_share(*curve, s) for s in (1e-4, 0.002, 0.005, 0.01, 0.03)]
        assert all(0 < s <= 1 for s in shares)
        assert all(a > b for a, b in zip(shares, shares[1:]))
        assert shares[0] > 0.9999


def test_a_small_error_costs_half_the_peak_curvature_times_its_variance():
    """For a smooth peak, E[mu(k + e)] = mu(k) + mu''(k) sigma^2 / 2 + O(sigma^4), so the
    best held share is 1 + mu''(k*) sigma^2 / (2 D) to first order (dry, wet)."""
    from dcee_abs.road import magic_formula_slope
    from dcee_abs.road.tyre import held_peak_share, magic_formula_peak_slip
    for s in (DRY, WET):
        B, C, D, E = s.coefficients
        k = magic_formula_peak_slip(B, C, E)
        h = 1e-5
        curv = (magic_formula_slope(k + h, B, C, 1.0, E)
                - magic_formula_slope(k - h, B, C, 1.0, E)) / (2 * h)
        sigma = 0.004
        assert 1 - held_peak_share(B, C, E, sigma) == pytest.approx(-curv * sigma ** 2 / 2,
                                                                    rel=0.05)


def test_a_pointed_peak_is_held_for_less_than_a_broad_one():
    """At the same slip error, the sharp world curve keeps a few per cent less of its
    peak than the paper's dry curve keeps of its own."""
    from dcee_abs.road.tyre import held_peak_share
    sharp = held_peak_share(*SHARP, 0.005)
    dry = held_peak_share(*DRY.coefficients[:2], DRY.E, 0.005)
    assert dry > 0.999
    assert sharp < 0.97
