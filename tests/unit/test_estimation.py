"""Estimator parts against hand-worked values, statistics and a Kalman filter."""

import numpy as np
import pytest

from dcee_abs.sensors import PAPER_NOISE_VARIANCE

from dcee_abs.estimation import (RESAMPLERS, AdaptiveThreshold, DoubleCornerModel,
                                 GaussianKernelRegulariser, MetropolisHastingsMove,
                                 RegularizedParticleFilter, bandwidth, effective_sample_size,
                                 lower_factor, weighted_covariance)
from dcee_abs.vehicle import jaguar_xj

VEH = jaguar_xj()


@pytest.mark.parametrize("name", sorted(RESAMPLERS))
def test_resamplers_are_unbiased(name):
    rng = np.random.default_rng(0)
    w = rng.dirichlet(np.full(12, 0.7))
    n, reps = 12, 20000
    resampler = RESAMPLERS[name]()
    counts = np.zeros(n)
    for _ in range(reps):
        idx = resampler.resample(w, rng)
        assert idx.shape == (n,) and idx.min() >= 0 and idx.max() < n
        counts += np.bincount(idx, minlength=n)
    mean = counts / reps
    # Multinomial variance bounds the others' (they only reduce it).
    sd = np.sqrt(n * w * (1 - w) / reps)
    assert np.all(np.abs(mean - n * w) < 5 * sd + 1e-12)


def test_resampler_draws_m_indices():
    idx = RESAMPLERS["stratified"]().resample(np.full(100, 0.01), np.random.default_rng(1), m=40)
    assert idx.shape == (40,)
    # Stratified on uniform weights: one draw per stratum of 2.5 particles.
    assert np.all(np.diff(idx) >= 0) and len(set(idx)) == 40


def test_effective_sample_size_by_hand():
    assert effective_sample_size(np.array([0.5, 0.25, 0.25])) == pytest.approx(1 / 0.375)
    assert effective_sample_size(np.full(8, 1 / 8)) == pytest.approx(8)


def test_threshold_eq19_by_hand():
    k = AdaptiveThreshold()
    assert k.gain(1.3) == pytest.approx(0.1)
    assert k.gain(0.3) == pytest.approx(0.25)
    assert k.gain(0.8) == pytest.approx(0.175)


def test_bandwidth_by_hand():
    # A = (4/9)^(1/11) = 0.928935..., 1000^(-1/11) = 0.533670...
    assert bandwidth(1000, 7) == pytest.approx(0.928935 * 0.533670, rel=1e-5)
    assert bandwidth(1000, 7) > bandwidth(4000, 7)


def test_weighted_covariance_by_hand():
    x = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    S = weighted_covariance(x, np.array([0.5, 0.25, 0.25]))
    assert np.allclose(S, [[0.28125, -0.09375], [-0.09375, 0.28125]])
    # Equal weights: the unbiased sample covariance.
    y = np.random.default_rng(2).normal(size=(50, 3))
    assert np.allclose(weighted_covariance(y, np.ones(50)), np.cov(y.T))


def _badly_scaled_covariance():
    scales = np.array([0.5, 1.2, 1.1, 4.0, 0.08, 0.3, 3.0])
    rng = np.random.default_rng(5)
    Q, _ = np.linalg.qr(rng.normal(size=(7, 7)))
    corr = Q @ np.diag(np.linspace(0.2, 2.5, 7)) @ Q.T
    d = np.sqrt(np.diag(corr))
    corr = corr / np.outer(d, d)
    return corr * np.outer(scales, scales)


def test_jitter_covariance_is_h2_S_with_the_lower_factor():
    S = _badly_scaled_covariance()
    n = 200_000
    reg = GaussianKernelRegulariser()
    jitter = reg.regularise(np.zeros((n, 7)), S, np.random.default_rng(3))
    h = bandwidth(n, 7)
    emp = np.cov(jitter.T) / h ** 2
    sd = np.sqrt(np.diag(S))
    assert np.allclose(emp / np.outer(sd, sd), S / np.outer(sd, sd), atol=0.02)
    # The bug class this guards against: the upper factor does not give S.
    U = np.linalg.cholesky(S).T
    assert not np.allclose((U @ U.T) / np.outer(sd, sd), S / np.outer(sd, sd), atol=0.05)


def test_floor_raises_small_jitter_and_keeps_the_kernel_covariance():
    """With a floor, the jitter is N(0, h^2 S + diag(extra^2)): every component's
    spread at least its floor, the kernel's correlations kept where the floor is idle."""
    S = _badly_scaled_covariance()
    n = 200_000
    h = bandwidth(n, 7)
    sd = h * np.sqrt(np.diag(S))
    floor = np.where(np.arange(7) % 2 == 0, 3.0 * sd, 0.0)      # raise every other component
    jitter = GaussianKernelRegulariser(floor=tuple(floor)).regularise(
        np.zeros((n, 7)), S, np.random.default_rng(4))
    emp = np.cov(jitter.T)
    expected = h * h * S + np.diag(np.maximum(floor ** 2 - sd ** 2, 0.0))
    esd = np.sqrt(np.diag(expected))
    assert np.allclose(emp / np.outer(esd, esd), expected / np.outer(esd, esd), atol=0.02)
    assert np.allclose(np.sqrt(np.diag(emp)), np.maximum(floor, sd), rtol=0.02)


def test_lower_factor_is_lapacks_cholesky_factor():
    S = _badly_scaled_covariance()
    D = lower_factor(S)
    ref = np.linalg.cholesky(S)
    assert np.all(np.triu(D, 1) == 0.0)
    assert np.allclose(D, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    assert np.allclose(D @ D.T, S, rtol=1e-12, atol=1e-15)
    # Not positive definite: the ridge fallback, still a lower factor of about S.
    bad = np.array([[1.0, 1.0], [1.0, 1.0]])
    F = lower_factor(bad)
    assert np.all(np.isfinite(F)) and np.allclose(F @ F.T, bad, atol=1e-5)


def test_lower_factor_survives_a_collapsed_component():
    S = np.diag([1.0, 0.0, 4.0])
    D = lower_factor(S)
    assert np.all(np.isfinite(D)) and np.allclose(D @ D.T, S, atol=1e-5)


def test_mh_move_leaves_its_target_invariant():
    rng = np.random.default_rng(4)
    n = 200_000
    x = np.abs(rng.normal(size=(n, 1)))                 # half-normal target on x > 0

    def log_target(v):
        return -0.5 * v[:, 0] ** 2

    def allowed(v):
        return v[:, 0] > 0

    move = MetropolisHastingsMove()
    rates = []
    for _ in range(10):
        x, acc = move.move(x, x + 0.9 * rng.normal(size=x.shape), log_target, rng, allowed=allowed)
        rates.append(acc.mean())
    assert x.min() > 0
    assert x.mean() == pytest.approx(np.sqrt(2 / np.pi), abs=5 * 0.6 / np.sqrt(n) * 3)
    assert (x ** 2).mean() == pytest.approx(1.0, abs=0.02)
    assert 0.3 < np.mean(rates) < 0.95


# ------------------------------------------------------------------ model
def test_model_free_rolling_is_an_equilibrium():
    model = DoubleCornerModel(VEH)
    chi = np.array([[20.0, 20.0 / VEH.R, 20.0 / VEH.R, 5.0, 1.46, 1.3, -10.35]])
    out = model.predict(chi, 0.0)
    assert np.allclose(out, chi, rtol=0, atol=1e-12)


def test_model_quasi_static_loads():
    model = DoubleCornerModel(VEH)
    U = np.array([20.0])
    f = model.forces(U, np.array([17.0 / VEH.R]), U / VEH.R, np.array([5.0]),
                     np.array([1.46]), np.array([1.3]), np.array([-10.35]))
    assert 2 * (f.Fz_f + f.Fz_r) == pytest.approx(VEH.m * VEH.g)
    a = -2 * (f.Fx_f + f.Fx_r) / VEH.m
    assert 2 * f.Fz_f == pytest.approx(VEH.m * VEH.g * 1.575 / 3.03 + VEH.m * a * VEH.h / 3.03)


def test_model_stable_for_stiff_particles_at_low_speed():
    """Explicit Euler at 1 ms blows up here (B C D = 54 at 0.6 m/s); ours must not."""
    chi = np.array([[0.6, 0.55 / VEH.R, 0.6 / VEH.R, 21.0, 1.6, 1.6, 0.0]])
    ref = DoubleCornerModel(VEH, substeps=200)
    ours = DoubleCornerModel(VEH)
    x_ref, x = chi.copy(), chi.copy()
    for _ in range(50):
        x_ref = ref.predict(x_ref, 300.0)
        x = ours.predict(x, 300.0)
        assert np.all(np.isfinite(x)) and 0 <= x[0, 1] * VEH.R <= 0.61
    assert x[0, 1] == pytest.approx(x_ref[0, 1], abs=0.05)
    assert x[0, 0] == pytest.approx(x_ref[0, 0], abs=1e-3)


# ----------------------------------------------------------------- filter
class _GaussianPrior:
    """A Gaussian prior on the states (for the Kalman comparison)."""

    def __init__(self, m0, P0):
        self.m0, self.P0 = np.asarray(m0), np.asarray(P0)

    def sample_params(self, n, rng):
        return np.tile([5.0, 1.4, 1.0, 0.0], (n, 1))

    def sample(self, y0, n, rng):
        out = np.empty((n, 7))
        out[:, :3] = rng.multivariate_normal(self.m0, self.P0, size=n)
        out[:, 3:] = self.sample_params(n, rng)
        return out


class _RandomWalk:
    """x_{k+1} = x_k + b + w, w ~ N(0, diag(q)), on the three states."""

    def __init__(self, b, q):
        self.b, self.q = np.asarray(b), np.asarray(q)

    def predict(self, values, u, rng):
        out = values.copy()
        out[:, :3] += self.b + rng.normal(size=(len(values), 3)) * np.sqrt(self.q)
        return out


class _Fixed:
    def __init__(self, k):
        self.k = k

    def gain(self, mean_D):
        return self.k


def _kalman(ys, m0, P0, b, q, r):
    m, P = np.asarray(m0, float), np.asarray(P0, float).diagonal().copy()
    means, variances = [], []
    for k, y in enumerate(ys):
        if k:
            m, P = m + b, P + q
        K = P / (P + r)
        m, P = m + K * (y - m), (1 - K) * P
        means.append(m.copy())
        variances.append(P.copy())
    return np.array(means), np.array(variances)


def test_plain_resampling_filter_matches_a_kalman_filter():
    rng = np.random.default_rng(8)
    b, q, r = np.array([-0.008, -0.03, -0.028]), np.array([0.01, 0.04, 0.02]), np.array([0.2, 0.5, 0.5])
    m0, P0 = np.array([20.0, 69.0, 69.0]), np.diag([0.25, 0.6, 0.6])
    x = m0.copy()                 # the truth starts at the prior mean
    ys = []
    for k in range(40):
        if k:
            x = x + b + rng.normal(size=3) * np.sqrt(q)
        ys.append(x + rng.normal(size=3) * np.sqrt(r))
    km, kv = _kalman(ys, m0, P0, b, q, r)
    n = 20000
    f = RegularizedParticleFilter(VEH, n, model=_RandomWalk(b, q), prior=_GaussianPrior(m0, P0),
                                  threshold=_Fixed(0.5), regulariser="none", trigger=None)
    post = f.reset(ys[0], np.random.default_rng(9))
    means, variances = [post.mean[:3]], [post.std[:3] ** 2]
    n_eff = [f.diagnostics["n_eff"]]
    for y in ys[1:]:
        post = f.step(y, 0.0)
        means.append(post.mean[:3])
        variances.append(post.std[:3] ** 2)
        n_eff.append(f.diagnostics["n_eff"])
    means, variances = np.array(means), np.array(variances)
    # Monte Carlo error: sd of the mean sqrt(P / N_eff), of the variance P sqrt(2 / N_eff);
    # allow 5 of them.  An early collapse carries forward, so use the smallest N_eff so far
    # (after each update, before resampling).
    n_eff = np.minimum.accumulate(np.array(n_eff))[:, None]
    assert n_eff[-1] > 2000      # a real test, not a collapsed filter
    assert np.all(np.abs(means - km) < 5 * np.sqrt(kv / n_eff))
    assert np.all(np.abs(variances / kv - 1) < 5 * np.sqrt(2 / n_eff))


class _CountingRegulariser(GaussianKernelRegulariser):
    calls = 0

    def regularise(self, values, S, rng):
        type(self).calls += 1
        return super().regularise(values, S, rng)


@pytest.mark.parametrize("gain,expect_calls", [(0.0, False), (1.0, True)])
def test_regularisation_only_after_a_resample(gain, expect_calls):
    _CountingRegulariser.calls = 0
    f = RegularizedParticleFilter(VEH, 200, threshold=_Fixed(gain),
                                  regulariser=_CountingRegulariser(), trigger=None)
    y = np.array([20.0, 68.9, 68.9])
    post = f.reset(y, np.random.default_rng(1))
    params0 = f.particles.values[:, 3:].copy()
    resamples = f.diagnostics["resampled"]
    for _ in range(20):
        post = f.step(y, 0.0)
        resamples += f.diagnostics["resampled"]
    assert _CountingRegulariser.calls == resamples
    assert (resamples > 0) == expect_calls
    if not expect_calls:
        assert np.array_equal(f.particles.values[:, 3:], params0)
    assert np.all(np.isfinite(post.mean))


def test_missing_measurements_are_skipped_and_counted():
    f = RegularizedParticleFilter(VEH, 300)
    post = f.reset(np.array([20.0, 68.9, 68.9]), np.random.default_rng(2))
    before = post.mean.copy()
    post = f.step(np.array([np.nan, np.nan, np.nan]), 0.0)
    assert f.diagnostics["missing"] == 1 and np.all(np.isfinite(post.mean))
    post = f.step(np.array([np.nan, 68.9, np.inf]), 0.0)
    assert f.diagnostics["missing"] == 1                  # partly usable: used
    assert np.all(np.isfinite(post.mean)) and np.all(np.isfinite(before))


def test_innovation_gate_drops_a_spike_but_not_a_lasting_change():
    """A reading 30 sigma off is left out and counted; the same offset for longer
    than gate_run readings is the world changing, and is taken in."""
    sd = np.sqrt(PAPER_NOISE_VARIANCE)
    rng = np.random.default_rng(5)
    f = RegularizedParticleFilter(VEH, 500, trigger=None)
    y = np.array([20.0, 20.0 / VEH.R, 20.0 / VEH.R])
    f.reset(y + rng.standard_normal(3) * sd, np.random.default_rng(1))
    for _ in range(30):
        f.step(y + rng.standard_normal(3) * sd, 0.0)
    assert f.diagnostics["rejected"] == 0
    spiked = y + rng.standard_normal(3) * sd
    spiked[1] += 30 * sd[1]
    before = f.posterior().mean.copy()
    f.step(spiked, 0.0)
    assert f.diagnostics["rejected"] == 1
    assert abs(f.posterior().mean[1] - before[1]) < 3 * sd[1]      # not pulled by it
    for k in range(6):                                          # a lasting offset
        spiked = y + rng.standard_normal(3) * sd
        spiked[1] += 30 * sd[1]
        f.step(spiked, 0.0)
    assert f.diagnostics["rejected"] == 3                       # gate_run = 3 in a row
    no_gate = RegularizedParticleFilter(VEH, 500, trigger=None, gate=None)
    no_gate.reset(y, np.random.default_rng(1))
    no_gate.step(spiked, 0.0)
    assert no_gate.diagnostics["rejected"] == 0
    with pytest.raises(ValueError, match="gate"):
        RegularizedParticleFilter(VEH, 500, gate=0.0)


def test_widen_noise_scales_the_likelihood_variances():
    f = RegularizedParticleFilter(VEH, 100)
    f.widen_noise([1.0, 10.0, 0.5])
    assert f.likelihood.variance == pytest.approx(
        (PAPER_NOISE_VARIANCE[0], 10 * PAPER_NOISE_VARIANCE[1], PAPER_NOISE_VARIANCE[2]))


def test_filter_is_deterministic_under_a_seed():
    def run(seed):
        f = RegularizedParticleFilter(VEH, 300)
        f.reset(np.array([20.0, 68.9, 68.9]), np.random.default_rng(seed))
        for k in range(30):
            post = f.step(np.array([20.0 - 0.008 * k, 68.0, 68.9]), 800.0)
        return post.mean
    assert np.array_equal(run(3), run(3)) and not np.array_equal(run(3), run(4))


def test_unknown_trigger_rejected():
    with pytest.raises(ValueError, match="'sometimes'"):
        RegularizedParticleFilter(VEH, 10, trigger="sometimes")


def test_requested_reset_redraws_parameters_and_keeps_states():
    f = RegularizedParticleFilter(VEH, 300, trigger=None)
    y = np.array([20.0, 68.9, 68.9])
    f.reset(y, np.random.default_rng(3))
    for _ in range(5):
        f.step(y, 0.0)
    before = f.particles.values.copy()
    f.request_reset()
    model_states = f.model.predict(before, 0.0)[:, :3]
    f.step(y, 0.0)
    assert f.diagnostics["reset"] == 1.0 and f.diagnostics["resets"] == 1.0
    # States carried through the prediction untouched by the reset (unless resampled).
    if not f.diagnostics["resampled"]:
        assert np.allclose(f.particles.values[:, :3], model_states)
    assert not np.allclose(f.particles.values[:, 3:], before[:, 3:])
    f.step(y, 0.0)
    assert f.diagnostics["reset"] == 0.0            # one request, one reset


def test_model_per_particle_torque_equals_one_call_per_torque():
    model = DoubleCornerModel(VEH)
    chi = np.array([[20.0, 19.0 / VEH.R, 20.0 / VEH.R, 10.0, 1.9, 1.0, 0.97],
                    [3.0, 2.7 / VEH.R, 3.0 / VEH.R, 12.0, 2.3 / 1.4, 0.8, 0.9]])
    together = model.predict(np.vstack([chi, chi]), np.array([500.0, 500.0, 1500.0, 1500.0]))
    assert np.array_equal(together[:2], model.predict(chi, 500.0))
    assert np.array_equal(together[2:], model.predict(chi, 1500.0))


def test_each_particle_takes_its_own_substeps_and_converges():
    """A stiff particle takes many sub-steps and a soft one few; each is predicted as if
    it were alone, and both approach a fine-step reference."""
    stiff = [1.0, 0.8 / VEH.R, 1.0 / VEH.R, 20.0, 1.6, 1.5, 0.5]        # needs many sub-steps
    soft = [1.0, 0.9 / VEH.R, 1.0 / VEH.R, 5.0, 1.3, 0.4, 0.5]          # needs few
    chi = np.array([stiff, soft])
    ref = DoubleCornerModel(VEH, substeps=400, max_substeps=400).predict(chi, 500.0)
    for ratio in (1.0, 2.0):
        model = DoubleCornerModel(VEH, step_ratio=ratio)
        counts = model.substep_counts(chi[:, 0], chi[:, 3], chi[:, 4], chi[:, 5])
        assert counts[0] > 2 * counts[1]
        both = model.predict(chi, 500.0)
        assert np.array_equal(both[0], model.predict(chi[:1], 500.0)[0])
        assert np.array_equal(both[1], model.predict(chi[1:], 500.0)[0])
        assert np.all(np.abs(both[:, 1] - ref[:, 1]) * VEH.R < 0.03)     # m/s of wheel speed


def test_step_ratio_scales_the_substep_count():
    """``ceil(dt / (r tau))`` with ``tau = I_w max(U, U_floor) / (R^2 B C D m g / 2)``."""
    U = np.array([20.0, 5.0, 1.0, 0.6, 0.2])
    B, C, D = np.full(5, 12.0), np.full(5, 1.5), np.full(5, 1.1)
    tau = VEH.I_w * np.maximum(U, 0.5) / (VEH.R ** 2 * B * C * D * VEH.m * VEH.g / 2)
    for ratio in (1.0, 2.0, 3.5):
        for below in (1.0, None):                                # None: the default, 5 m/s
            model = (DoubleCornerModel(VEH, step_ratio=ratio) if below is None
                     else DoubleCornerModel(VEH, step_ratio=ratio, step_ratio_below=below))
            want = np.clip(np.ceil(1e-3 / (np.where(U < (below or 5.0), ratio, 1.0) * tau)), 1,
                           model.max_substeps)
            assert np.array_equal(model.substep_counts(U, B, C, D), want)
    everywhere = DoubleCornerModel(VEH, step_ratio=2.0, step_ratio_below=np.inf)
    assert np.array_equal(everywhere.substep_counts(U, B, C, D),
                          np.clip(np.ceil(1e-3 / (2.0 * tau)), 1, 40))
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="step_ratio"):
            DoubleCornerModel(VEH, step_ratio=bad)
    with pytest.raises(ValueError, match="step_ratio_below"):
        DoubleCornerModel(VEH, step_ratio_below=-1.0)


def test_compiled_helpers_match_their_numpy_formulas():
    from dcee_abs.estimation.particles import take_rows, weighted_mean
    from dcee_abs.estimation.prior import physical
    from dcee_abs.estimation.regularisation import add_correlated_normals
    rng = np.random.default_rng(11)
    x = rng.normal(size=(300, 7)) * [20, 60, 60, 10, 1.5, 1, 3]
    w = rng.random(300)
    w /= w.sum()
    assert np.allclose(weighted_mean(x, w), w @ x, rtol=1e-13, atol=1e-12)
    idx = rng.integers(0, 300, 500)
    assert np.array_equal(take_rows(x, idx), x[idx])
    with pytest.raises(IndexError):
        take_rows(x, np.array([300]))
    L = lower_factor(_badly_scaled_covariance())
    for bits in (np.random.PCG64, np.random.Philox, np.random.MT19937):
        # drawn inside the kernel: the same normals as numpy's, and the generator left
        # where numpy's call leaves it, whatever its bit generator
        mine, numpys = np.random.Generator(bits(4)), np.random.Generator(bits(4))
        got = add_correlated_normals(x, L, mine)
        want = x + numpys.standard_normal(x.shape) @ L.T
        assert np.allclose(got, want, rtol=1e-13, atol=1e-12)
        assert mine.random() == numpys.random()
    x[:5, 3:6] = [[1, 1, 1], [-1, 1, 1], [1, 0, 1], [1, 2.5, 1], [1, 1, -0.1]]
    assert physical(x)[:5].tolist() == [True, False, False, False, False]


def test_stratified_points_are_numpys_formula():
    """The compiled draw uses the generator as ``(arange(m) + rng.random(m)) / m`` does."""
    from dcee_abs.estimation.resampling import StratifiedResampler, _search
    w = np.random.default_rng(2).dirichlet(np.ones(50))
    got = StratifiedResampler().resample(w, np.random.default_rng(9), 80)
    rng = np.random.default_rng(9)
    assert np.array_equal(got, _search(w, (np.arange(80) + rng.random(80)) / 80))


def test_mh_move_uses_the_given_current_target_and_rejects_disallowed():
    x = np.zeros((4, 7))
    prop = np.ones((4, 7))
    move = MetropolisHastingsMove()
    # Current target -inf: every allowed proposal is accepted; the mask rejects one.
    out, acc = move.move(x, prop, lambda v: np.zeros(len(v)), np.random.default_rng(0),
                         log_target_current=np.full(4, -np.inf),
                         allowed=lambda v: np.array([True, True, False, True]))
    assert acc.tolist() == [True, True, False, True]
    assert np.array_equal(out[2], x[2]) and np.array_equal(out[0], prop[0])
    # Proposals impossible: none accepted.
    out, acc = move.move(x, prop, lambda v: np.full(len(v), -np.inf), np.random.default_rng(0),
                         log_target_current=np.zeros(4))
    assert not acc.any() and np.array_equal(out, x)
    # Both impossible (-inf - -inf is NaN): rejected, as log(u) < NaN is false.
    out, acc = move.move(x, prop, lambda v: np.full(len(v), -np.inf), np.random.default_rng(0),
                         log_target_current=np.full(4, -np.inf))
    assert not acc.any()


def test_floor_jitter_is_one_gaussian_of_the_kernel_plus_the_floor():
    """Eq. (20) with floors: covariance h^2 S + diag(max(floor^2 - h^2 S_jj, 0))."""
    S = _badly_scaled_covariance()
    n, floor = 200_000, np.array([0.0, 0.0, 0.0, 0.1, 0.01, 0.01, 0.1])
    got = GaussianKernelRegulariser(floor=tuple(floor)).regularise(
        np.zeros((n, 7)), S, np.random.default_rng(7))
    h = bandwidth(n, 7)
    want = h ** 2 * S + np.diag(np.maximum(floor ** 2 - h ** 2 * np.diag(S), 0.0))
    sd = np.sqrt(np.diag(want))
    assert np.allclose(np.cov(got.T) / np.outer(sd, sd), want / np.outer(sd, sd), atol=0.01)


def test_compiled_search_matches_numpy_searchsorted():
    from dcee_abs.estimation.resampling import _search
    rng = np.random.default_rng(8)
    for n, m in [(2000, 2000), (2000, 40), (5, 100), (1, 3)]:
        w = rng.random(n)
        w /= w.sum()
        cdf = np.cumsum(w)
        cdf[-1] = 1.0
        for points in (np.sort(rng.random(m)), rng.random(m), np.r_[cdf[: min(n, m)], 1.0]):
            ref = np.minimum(np.searchsorted(cdf, points, side="right"), n - 1)
            assert np.array_equal(_search(w, points), ref)


def test_relative_floor_scales_with_the_mean_and_the_larger_floor_applies():
    S = np.diag([1e-8] * 7)                       # a collapsed set: only floors move it
    n = 100_000
    values = np.zeros((n, 7))
    values[:, 5] = 1.3                            # D of every particle
    values[:, 3] = 10.0
    reg = GaussianKernelRegulariser(floor=(0, 0, 0, 0.1, 0, 0.01, 0),
                                    relative_floor=(0, 0, 0, 0, 0, 0.015, 0))
    sd = (reg.regularise(values, S, np.random.default_rng(9)) - values).std(axis=0)
    assert sd[5] == pytest.approx(0.015 * 1.3, rel=0.02)           # relative wins on dry
    assert sd[3] == pytest.approx(0.1, rel=0.02)                    # absolute elsewhere
    values[:, 5] = 0.3                                              # snow: absolute wins
    sd = (reg.regularise(values, S, np.random.default_rng(9)) - values).std(axis=0)
    assert sd[5] == pytest.approx(0.01, rel=0.02)


def test_eq_22_kernel_on_leading_columns_is_the_covariance_of_the_copy():
    from dcee_abs.estimation._kernels import weighted_mean_cov
    rng = np.random.default_rng(10)
    full = rng.normal([20.0, 60.0, 68.0, 10, 1.5, 1, 0], [0.3, 2.0, 0.5, 1, 0.1, 0.1, 1], (500, 7))
    w = rng.random(500)
    mean, cov = weighted_mean_cov(full, w, 3)                   # the leading three columns
    assert np.allclose(mean, (w / w.sum()) @ full[:, :3], rtol=1e-13)
    dev = full[:, :3] - mean
    by_hand = 500 / 499 * (dev.T * w) @ dev / w.sum()
    assert np.allclose(cov, by_hand, rtol=1e-11, atol=1e-14)
    assert np.allclose(cov, weighted_covariance(np.ascontiguousarray(full[:, :3]), w), rtol=1e-13)


def test_normalised_innovation_matches_the_plain_formula_and_skips_missing():
    from dcee_abs.estimation._kernels import normalised_innovation
    rng = np.random.default_rng(11)
    v = rng.normal([20.0, 60.0, 68.0], [0.3, 2.0, 0.5], (400, 3))
    w = rng.random(400)
    w /= w.sum()
    var = np.array([0.2, 0.5, 0.5])
    y = np.array([20.4, 61.0, 67.5])
    P = weighted_covariance(v, w) + np.diag(var)
    nu = y - w @ v
    assert normalised_innovation(v, w, y, var) == pytest.approx(nu @ np.linalg.solve(P, nu), rel=1e-10)
    y2 = y.copy()
    y2[1] = np.nan
    ok = [0, 2]
    q = nu[ok] @ np.linalg.solve(P[np.ix_(ok, ok)], nu[ok]) / 2 * 3
    assert normalised_innovation(v, w, y2, var) == pytest.approx(q, rel=1e-10)
    assert np.isnan(normalised_innovation(v, w, np.full(3, np.nan), var))


@pytest.mark.parametrize("d", range(1, 10))
def test_the_weighted_mean_sums_each_column_in_row_order(d):
    """Any number of columns (summed four at a time) gives each column's plain sum of
    ``w_i x_i`` in row order, added to what ``out`` held (from column ``first``)."""
    from dcee_abs.estimation._kernels import weighted_mean_into
    rng = np.random.default_rng(d)
    x = rng.normal(size=(257, d + 2)) * 10.0 ** rng.integers(-3, 4, d + 2)
    w = rng.random(257)
    out = np.full(d, 0.5)
    weighted_mean_into(x, w, out, 1)
    for j in range(d):
        acc = 0.5
        for i in range(257):
            acc += w[i] * x[i, 1 + j]
        assert out[j] == pytest.approx(acc, rel=1e-12, abs=1e-12 * np.abs(w @ x[:, 1 + j]).max())


def test_the_gate_and_the_trigger_read_the_same_moments_as_alone():
    """The filter computes the predicted readings' mean and covariance once a step for
    both the gate and the trigger; each gives the number it gives from the particles."""
    from dcee_abs.estimation._kernels import (component_innovations, normalised_innovation,
                                              normalised_innovation_of, state_moments)
    rng = np.random.default_rng(12)
    v = np.ascontiguousarray(rng.normal([20.0, 60.0, 68.0, 10, 1.9, 1, 0.97],
                                        [0.3, 2.0, 0.5, 1, 0.1, 0.1, 0.01], (400, 7)))
    w = rng.random(400)
    w /= w.sum()
    var = np.array([0.2, 0.5, 0.5])
    mean, cov = np.empty(3), np.empty((3, 3))
    state_moments(v, w, mean, cov)
    assert np.allclose(mean, w @ v[:, :3], rtol=1e-13)
    assert np.allclose(cov, weighted_covariance(np.ascontiguousarray(v[:, :3]), w), rtol=1e-12)
    for y in (np.array([20.4, 61.0, 67.5]), np.array([20.4, np.nan, 67.5])):
        assert normalised_innovation_of(mean, cov, y, var) == normalised_innovation(v, w, y, var)
        z = np.empty(3)
        component_innovations(mean, cov, y, var, z)
        want = (y - mean) / np.sqrt(np.diag(cov) + var)
        assert np.allclose(z, want, rtol=1e-14, equal_nan=True)


def test_a_measurement_less_sure_than_the_data_sheet_weighs_as_a_wider_likelihood():
    """``variance_scale`` (a toothed ring's old reading) is the likelihood with the
    variances scaled, for this measurement only."""
    from dcee_abs.estimation.likelihood import GaussianLikelihood
    rng = np.random.default_rng(4)
    states = rng.normal([20.0, 60.0, 66.0], 1.0, size=(50, 3))
    y = np.array([20.3, 59.0, 66.4])
    scale = np.array([1.0, 9.0, 2.0])
    base = GaussianLikelihood()
    wide = GaussianLikelihood(variance=tuple(np.asarray(base.variance) * scale))
    assert np.allclose(base.log_likelihood(states, y, scale), wide.log_likelihood(states, y),
                       rtol=1e-12)
    f = RegularizedParticleFilter(n=200)
    f.reset(y, np.random.default_rng(0))
    f.step(y, 500.0, variance_scale=scale)
    assert f._variance() == pytest.approx(np.asarray(base.variance) * scale)
    f.step(y, 500.0)
    assert f._variance() == pytest.approx(np.asarray(base.variance))   # this step only


class _Named(GaussianKernelRegulariser):
    """A kernel regulariser that records each call under its name."""

    def __init__(self, name, log):
        super().__init__()
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "log", log)

    def regularise(self, values, S, rng):
        self.log.append(self.name)
        return super().regularise(values, S, rng)


def test_settled_regulariser_only_after_settle_time_since_the_start_and_each_reset():
    """Every update resamples (gain 1); the first regulariser jitters for the first
    settle_time of updates and again for as long after a reset, the settled one
    otherwise, and the diagnostic says which."""
    log = []
    dt, settle = 1e-3, 0.005                                # five updates
    f = RegularizedParticleFilter(VEH, 200, dt=dt, threshold=_Fixed(1.0), trigger=None,
                                  regulariser=_Named("open", log),
                                  settled_regulariser=_Named("settled", log),
                                  settle_time=settle)
    y = np.array([20.0, 68.9, 68.9])
    f.reset(y, np.random.default_rng(1))
    log.clear()
    settled = []
    for k in range(1, 13):
        if k == 8:
            f.request_reset()
        f.step(y, 0.0)
        settled.append(f.diagnostics["settled"])
    # updates 1-4 open, 5-7 settled, the reset at 8 opens 8-12 (counted from 8 anew)
    expect = ["open"] * 4 + ["settled"] * 3 + ["open"] * 5
    assert log == expect
    assert settled == [float(x == "settled") for x in expect]


def test_without_a_settled_regulariser_the_filter_is_unchanged():
    y = np.array([20.0, 68.9, 68.9])
    runs = []
    for settled in (None, GaussianKernelRegulariser()):
        f = RegularizedParticleFilter(VEH, 300, regulariser=GaussianKernelRegulariser(),
                                      settled_regulariser=settled, settle_time=0.01)
        f.reset(y, np.random.default_rng(4))
        for _ in range(40):
            f.step(y + 0.01, 50.0)
        assert f.diagnostics["settled"] == float(settled is not None)
        runs.append(f.particles.values.copy())
    assert np.array_equal(runs[0], runs[1])          # the same jitter either way
    with pytest.raises(ValueError, match="settle_time"):
        RegularizedParticleFilter(VEH, 300, settle_time=-0.1)


def test_a_user_trigger_without_a_moments_keyword_still_works():
    """The filter hands its shared moments only to a trigger that says it takes them."""
    from dcee_abs.estimation import RegularizedParticleFilter
    calls = []

    class Plain:
        needs_P = False

        def reset(self):
            pass

        def fires(self, P, *, values, weights, y, variance):
            calls.append(y)
            return False

    f = RegularizedParticleFilter(VEH, 100, trigger=Plain())
    y = np.array([20.0, 20.0 / VEH.R, 20.0 / VEH.R])
    f.reset(y, np.random.default_rng(0))
    f.step(y, 0.0)
    assert len(calls) == 1
