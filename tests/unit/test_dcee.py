"""DCEE: predicted observations, the cost and the action choice."""

import numpy as np
import pytest

from dcee_abs import DRY, InputError, make_controller, simulate
from dcee_abs.control import ControlContext, Measurement
from dcee_abs.control.dcee import DCEEController
from dcee_abs.vehicle import jaguar_xj

VEH = jaguar_xj()


def _ready(**kw):
    c = DCEEController(particles=200, **kw)
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0)))
    c.step(Measurement(0, 0.0, np.array([20.0, 20.0 / VEH.R, 20.0 / VEH.R]), 0.0))
    return c


def _dry_particles(M, U=20.0, kappa=-0.05):
    chi = np.array([U, U * (1 + kappa) / VEH.R, U / VEH.R, *DRY.coefficients])
    return np.tile(chi, (M, 1))


def test_identical_particles_give_their_own_force_and_no_uncertainty():
    c = _ready()
    sub = _dry_particles(40)
    u = np.array([0.0, 1000.0, 2000.0])
    F_bar, F_star_bar, P = c.evaluate(sub, u)
    pred = c.filter.model.predict(np.tile(sub[:1], (3, 1)), u)
    F, F_star = c.filter.model.braking_force_and_peak(pred)
    assert np.allclose(F_bar, F) and np.allclose(F_star_bar, F_star)
    assert np.allclose(P, 0.0, atol=1e-6)


def test_uncertain_peak_gives_positive_P_and_information_lowers_it():
    c = _ready()
    sub = _dry_particles(40, kappa=-0.12)
    sub[:, 5] = np.linspace(0.9, 1.6, 40)            # unsure of D
    u = np.array([1500.0])
    _, _, P = c.evaluate(sub, u)
    assert P[0] > 0
    # Prior variance of F - F* over the particles, without hypothetical measurements:
    pred = c.filter.model.predict(sub, np.full(40, 1500.0))
    F, F_star = c.filter.model.braking_force_and_peak(pred)
    assert P[0] < np.var(F - F_star)


@pytest.mark.parametrize("kappa,sign", [(-0.03, 1), (-0.45, -1)])
def test_certain_model_pushes_slip_toward_the_peak(kappa, sign):
    """Below the optimal slip more torque; far past it less."""
    c = _ready()
    sub = _dry_particles(40, kappa=kappa)
    u_prev = 1200.0
    u = np.clip(u_prev + c.actions, 0, VEH.brake_torque_max)
    F_bar, F_star_bar, P = c.evaluate(sub, u)
    J = (F_bar - F_star_bar) ** 2 + P
    tau = c.actions[int(np.argmin(J))]
    assert np.sign(tau) == sign


def test_torque_stays_in_range_and_runs_are_reproducible():
    from dcee_abs import simulate
    a = simulate(make_controller("dcee", particles=200), "wet", 3.0, seed=5)
    b = simulate(make_controller("dcee", particles=200), "wet", 3.0, seed=5)
    assert np.array_equal(a["torque"], b["torque"])
    assert a["torque"].min() >= 0 and a["torque"].max() <= VEH.brake_torque_max
    assert a.estimator is not None and "ctrl_F_bar" in a.signals


@pytest.mark.parametrize("kw,needle", [({"M": 1}, "M=1"), ({"cost": "cubic"}, "cubic"),
                                       ({"actions": (5.0,)}, "actions"),
                                       ({"sigma_f": 0}, "sigma_f")])
def test_bad_settings(kw, needle):
    with pytest.raises(InputError, match=needle):
        make_controller("dcee", **kw)


@pytest.mark.parametrize("retrogressive", [True, False])
def test_persistent_force_gap_requests_a_reset(retrogressive):
    c = _ready(retrogressive=retrogressive)
    for k in range(200):
        c._watch_gap(0.2 + k * 1e-3, 4000.0, 6000.0, STABLE)   # a 33 % gap
        if c.filter._reset_requested:
            break
    assert c.filter._reset_requested == retrogressive
    if retrogressive:
        assert 48 <= k <= 51                         # after 50 ms of gap (one from _ready)
    d = _ready()
    for k in range(200):                             # near the peak: no request
        d._watch_gap(0.2 + k * 1e-3, 5990.0, 6000.0, STABLE)
    assert not d.filter._reset_requested


#: Particles of the paper's dry curve at a slip of -0.05, before its peak (-0.17).
STABLE = _dry_particles(40, kappa=-0.05)
#: A sharp curve (C = 2, E = -10: the world's) whose friction collapses behind its peak
#: at a slip of 0.022: at -0.1 it holds 0.13 of its peak.
SHARP = (24.6, 2.0, 0.244, -10.3)


def test_no_force_gap_reset_while_the_belief_has_the_wheel_behind_a_collapsed_peak():
    """Behind the peak of a curve whose friction collapses the gap is what the wheel
    spinning up shows, not a wrong belief: a reset (the whole prior drawn again) would
    throw the right curve away (0.9.2: on the sharp curve from 6 m/s down, 13 resets,
    each to a believed peak of 0.8 where the road had 0.24)."""
    behind = _dry_particles(40, kappa=-0.1)
    behind[:, 3:] = SHARP
    model = _ready().filter.model
    f = model.forces(*(behind[:, i] for i in range(7)))
    assert np.all(f.dFx_f < 0) and np.all(-f.Fx_f < 0.5 * 0.244 * f.Fz_f)   # (the premise)
    c = _ready()
    for k in range(200):
        c._watch_gap(0.2 + k * 1e-3, 300.0, 1100.0, behind)
    assert not c.filter._reset_requested
    before = behind.copy()                            # the same curve, before its peak
    before[:, 1] = 20.0 * (1 - 0.01) / VEH.R
    for k in range(200):
        c._watch_gap(0.4 + k * 1e-3, 300.0, 1100.0, before)
        if c.filter._reset_requested:
            break
    assert c.filter._reset_requested and 48 <= k <= 51
    c.filter._reset_requested = False
    for k in range(100):                              # behind the peak again: the gap
        c._watch_gap(0.6 + k * 1e-3, 300.0, 1100.0, behind)   # has not closed, so
    for k in range(200):                              # it does not fire again
        c._watch_gap(0.7 + k * 1e-3, 300.0, 1100.0, before)
    assert not c.filter._reset_requested


def test_a_force_gap_resets_once_until_it_closes():
    """A reset that did not close the gap is not asked for again every 0.1 s (where
    the filter cannot learn the curve again, each would draw the whole prior anew);
    once the gap has closed, the next one asks again."""
    c = _ready()
    asked = []
    for k in range(1000):                            # a gap that lasts a second
        c._watch_gap(0.2 + k * 1e-3, 4000.0, 6000.0, STABLE)
        if c.filter._reset_requested:
            asked.append(k)
            c.filter._reset_requested = False        # (the filter's next step takes it)
    assert len(asked) == 1 and 48 <= asked[0] <= 51
    c._watch_gap(1.2, 5990.0, 6000.0, STABLE)     # it closes for one period
    for k in range(1, 200):                          # and opens again
        c._watch_gap(1.2 + k * 1e-3, 4000.0, 6000.0, STABLE)
        if c.filter._reset_requested:
            break
    assert c.filter._reset_requested and 48 <= k <= 51


def _reference_terms(F, F_star, sigma_f):
    """Eqs. (25)-(27) written plainly with numpy: the compiled kernel's oracle."""
    d = (F[:, None, :] - F[:, :, None]) / sigma_f           # [a, j, m]
    w = np.exp(-0.5 * d * d)
    w /= w.sum(axis=2, keepdims=True)
    F_j = np.einsum("ajm,am->aj", w, F)
    Fs_j = np.einsum("ajm,am->aj", w, F_star)
    e = F - F_star
    P_j = np.einsum("ajm,ajm->aj", w, (e[:, None, :] - (F_j - Fs_j)[:, :, None]) ** 2)
    return F_j.mean(axis=1), Fs_j.mean(axis=1), P_j.mean(axis=1)


def test_compiled_dual_terms_match_the_plain_formula():
    from dcee_abs.control._kernels import dual_terms
    rng = np.random.default_rng(4)
    F = rng.normal(3000.0, 400.0, (7, 40))
    F_star = F + rng.normal(600.0, 150.0, (7, 40))
    out = np.empty((3, 7))
    dual_terms(F, F_star, 250.0, out)
    for ours, ref in zip(out, _reference_terms(F, F_star, 250.0)):
        assert np.allclose(ours, ref, rtol=1e-12, atol=1e-9)


def test_evaluate_predicts_each_action_like_the_model_does():
    """The fused kernel = model.predict per action, then the plain formula."""
    c = _ready()
    rng = np.random.default_rng(5)
    sub = _dry_particles(40, kappa=-0.08)
    sub[:, 3] *= rng.uniform(0.8, 1.2, 40)
    sub[:, 5] = rng.uniform(0.8, 1.4, 40)
    u = np.array([0.0, 700.0, 1400.0, 2100.0])
    model = c.filter.model
    F = np.empty((4, 40))
    F_star = np.empty((4, 40))
    for a, ua in enumerate(u):
        F[a], F_star[a] = model.braking_force_and_peak(model.predict(sub, ua))
    for ours, ref in zip(c.evaluate(sub, u), _reference_terms(F, F_star, c.sigma_f)):
        assert np.allclose(ours, ref, rtol=1e-12, atol=1e-9)


def test_evaluate_over_a_horizon_holds_each_torque_that_many_periods():
    c = _ready()
    sub = _dry_particles(40, kappa=-0.03)
    sub[:, 5] = np.random.default_rng(6).uniform(0.6, 1.2, 40)
    u = np.array([0.0, 1000.0, 3000.0])
    model = c.filter.model
    F = np.empty((3, 40))
    F_star = np.empty((3, 40))
    for a, ua in enumerate(u):
        x = sub
        for _ in range(4):
            x = model.predict(x, ua)
        F[a], F_star[a] = model.braking_force_and_peak(x)
    for ours, ref in zip(c.evaluate(sub, u, periods=4), _reference_terms(F, F_star, c.sigma_f)):
        assert np.allclose(ours, ref, rtol=1e-12, atol=1e-9)
    with pytest.raises(ValueError, match="periods=0"):
        model.predicted_force_and_peak(sub, u, periods=0)


@pytest.mark.parametrize("U,curve,periods", [(20.0, DRY.coefficients, 1),
                                             (2.0, DRY.coefficients, 1),
                                             (1.0, DRY.coefficients, 2),
                                             (0.5, DRY.coefficients, 5),
                                             (20.0, SHARP, 1), (5.0, SHARP, 3),
                                             (2.0, SHARP, 8), (0.5, SHARP, 10)])
def test_the_horizon_grows_where_one_step_moves_the_slip_past_the_peak(U, curve, periods):
    """Periods held = the slip the largest step (400 N m) moves in one period,
    ``400 R dt / (I_w U)``, over a quarter of the believed peak slip (dry 0.150, the
    sharp curve 0.022), rounded, in 1..10."""
    c = _ready()

    class Post:
        mean = np.array([U, U / VEH.R, U / VEH.R, *curve])
    assert c._horizon(Post) == periods
    assert _ready(horizon_fraction=0.0)._horizon(Post) == 1      # the paper's one period


@pytest.mark.parametrize("actuator,kw,periods",
                         [("hydraulic", {}, 12),                  # 2 ms dead + 10 ms lag
                          ("hydraulic:tau=0.02,dead=0.0035", {}, 24),
                          ("hydraulic", {"brake_horizon": False}, 1),
                          ("hydraulic", {"model_actuator": False}, 1),   # not told
                          ("ideal", {}, 1),
                          ("hydraulic", {"horizon_fraction": 0.0}, 12)])
def test_a_told_lagging_brake_holds_each_candidate_through_its_lag(actuator, kw, periods):
    """At 20 m/s on dry the slip rule gives one period; a told brake's dead time and
    time constant, in periods, rounded up, are the least."""
    c = DCEEController(particles=200, **kw)
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0),
                           actuator=actuator))

    class Post:
        mean = np.array([20.0, 20.0 / VEH.R, 20.0 / VEH.R, *DRY.coefficients])
    assert c._horizon(Post) == periods


def test_paper_settings_keep_one_period_with_a_lagging_brake():
    from dcee_abs.control.dcee import PAPER_SETTINGS
    c = DCEEController(particles=200, **PAPER_SETTINGS)
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0),
                           actuator="hydraulic"))

    class Post:
        mean = np.array([20.0, 20.0 / VEH.R, 20.0 / VEH.R, *DRY.coefficients])
    assert c._horizon(Post) == 1


@pytest.mark.parametrize("U,periods", [(5.0, 12), (4.0, 1), (1.0, 2)])
def test_below_15_kmh_the_brake_lag_no_longer_extends_the_horizon(U, periods):
    """(the slip rule alone there: dry, 1 period at 4 m/s, 2 at 1 m/s)"""
    c = DCEEController(particles=200)
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0),
                           actuator="hydraulic"))

    class Post:
        mean = np.array([U, U / VEH.R, U / VEH.R, *DRY.coefficients])
    assert c._horizon(Post) == periods


def test_the_extra_interval_is_the_period_by_period_prediction_to_within_two_percent():
    """Periods after the first as one interval, with the model's sub-step rule: on the
    paper's dry curve at 20 m/s, forces within 2 % of the peak force of the
    period-by-period prediction over 12 periods; none at all is the same to the bit."""
    from dcee_abs.estimation import DoubleCornerModel
    model = DoubleCornerModel(VEH)
    rng = np.random.default_rng(0)
    k = rng.uniform(0.0, 0.2, 40)
    sub = np.column_stack([np.full(40, 20.0), 20.0 * (1 - k) / VEH.R, np.full(40, 20.0 / VEH.R),
                           np.tile(DRY.coefficients, (40, 1))])
    u = np.linspace(600.0, 2400.0, 7)
    F, F_star = model.predicted_force_and_peak(sub, u, periods=12)
    G, G_star = model.predicted_force_and_peak(sub, u, periods=1, extra=11)
    assert np.max(np.abs(F - G)) < 0.02 * np.max(F_star)
    assert not np.array_equal(F, G)                 # (it is another integration)
    H, _ = model.predicted_force_and_peak(sub, u, periods=3, extra=0)
    assert np.array_equal(H, model.predicted_force_and_peak(sub, u, periods=3)[0])
    with pytest.raises(ValueError, match="extra"):
        model.predicted_force_and_peak(sub, u, extra=-1)


@pytest.mark.parametrize("kw,needle", [({"horizon_fraction": -1.0}, "horizon_fraction"),
                                       ({"horizon_fraction": float("inf")}, "horizon_fraction"),
                                       ({"horizon_max": 0}, "horizon_max"),
                                       ({"horizon_max": 2.5}, "horizon_max")])
def test_bad_horizons_are_named(kw, needle):
    with pytest.raises(ValueError, match=needle):
        DCEEController(**kw)


def test_the_inner_filter_takes_the_given_prior():
    from dcee_abs.control.base import ControlContext
    from dcee_abs.estimation import UniformPrior
    from dcee_abs.vehicle import VehicleParams
    prior = UniformPrior(B=(4.0, 60.0))
    c = DCEEController(particles=100, prior=prior)
    c.reset(ControlContext(VehicleParams(), 1e-3, 3000.0, np.random.default_rng(0)))
    assert c.filter.prior is prior and "prior" in c.describe()
    with pytest.raises(ValueError, match="UniformPrior"):
        DCEEController(prior=(4.0, 60.0))


@pytest.mark.parametrize("n", [-5, 0, 1, 2.7, True, 10 ** 8, "100"])
def test_particle_counts_that_are_not_counts_are_named(n):
    with pytest.raises(ValueError, match="particle count"):
        DCEEController(particles=n)
    from dcee_abs.estimation import RegularizedParticleFilter
    with pytest.raises(ValueError, match="particle count"):
        RegularizedParticleFilter(n=n)


def test_told_of_the_ideal_brake_dcee_runs_as_before():
    from dcee_abs.control.dcee import DCEEController
    a = simulate(DCEEController(particles=300, model_actuator=False), "dry", 6.0, seed=2)
    b = simulate(DCEEController(particles=300), "dry", 6.0, seed=2)      # told: the default
    assert np.array_equal(a["torque"], b["torque"]) and np.array_equal(a["U"], b["U"])


def test_told_of_a_slow_brake_dcee_steps_from_the_torque_it_reached():
    """Anti-windup: the increments go onto the brake's torque, not onto a command the
    brake is far behind."""
    from dcee_abs.control.base import ControlContext, Measurement
    from dcee_abs.control.dcee import DEFAULT_ACTIONS, DCEEController
    from dcee_abs.vehicle import VehicleParams
    c = DCEEController(particles=100)
    c.reset(ControlContext(VehicleParams(), 1e-3, 3000.0, np.random.default_rng(0),
                           actuator="hydraulic"))
    y = np.array([20.0, 20.0 / 0.29, 20.0 / 0.29])
    u = c.step(Measurement(0, 0.0, y, 0.0))
    for k in range(1, 6):
        u = c.step(Measurement(k, k * 1e-3, y, 3000.0))         # asked for full torque
        reached = c._brake.torque
        assert reached < 1000.0                                 # the brake is far behind
        assert reached + min(DEFAULT_ACTIONS) - 1e-9 <= u <= reached + max(DEFAULT_ACTIONS) + 1e-9


def test_told_of_a_hydraulic_brake_dcee_judges_torques_as_they_arrive():
    import math
    from dcee_abs.control.base import ControlContext
    from dcee_abs.control.dcee import DCEEController
    from dcee_abs.vehicle import VehicleParams
    c = DCEEController(particles=100, model_actuator=True)
    c.reset(ControlContext(VehicleParams(), 1e-3, 3000.0, np.random.default_rng(0),
                           actuator="hydraulic:tau=0.01,dead=0.002,rate=1e9"))
    arriving = c._arriving(np.array([0.0, 1000.0, 2000.0]))
    # from rest: the command is held 3 periods, the first two of them dead time
    lag = 1 - math.exp(-1e-3 / 0.01)
    assert np.allclose(arriving, np.array([0.0, 1000.0, 2000.0]) * 0.5 * lag)


def test_with_the_brake_horizon_dcee_judges_the_torque_the_brake_reaches():
    """``reached_torque``: the hydraulic preset from 1000 N m, commands 0 / 1000 / 2000 /
    3000 N m held for the lag (12 periods) after they arrive: what an independent brake
    stepped by hand gives in that period (its rate limit, 30 N m per period, and lag
    spread them by hundreds of N m, where the first period's torque spreads them by at
    most 60); off, the first period's; below 15 km/h the first period's too."""
    from dcee_abs.vehicle.actuator import HydraulicBrake
    commands = np.array([0.0, 1000.0, 2000.0, 3000.0])
    got = {}
    for on in (True, False):
        c = DCEEController(particles=100, reached_torque=on)
        c.reset(ControlContext(VEH, 1e-3, 3000.0, np.random.default_rng(0), actuator="hydraulic"))
        for _ in range(200):
            c._brake.apply(1000.0)
        got[on] = c._arriving(commands, c._brake_periods if on else 0)
    expected = []
    for command in commands:
        b = HydraulicBrake()
        b.reset(1e-3, 3000.0)
        for _ in range(200):
            b.apply(1000.0)
        torque = [b.apply(command) for _ in range(3 + 12)][-1]
        expected.append(torque)
    assert got[True] == pytest.approx(expected, rel=1e-12)
    assert np.ptp(got[True]) > 300.0 and np.ptp(got[False]) <= 60.0 + 1e-9

    class Post:
        mean = np.array([4.0, 4.0 / VEH.R, 4.0 / VEH.R, *DRY.coefficients])
    assert c._lag_periods(Post) == 0          # (the step passes this lag to _arriving)


# ---------------------------------------------------------------- the held peak
@pytest.mark.parametrize("bad", [0.0, -0.05, float("nan"), float("inf"), True])
def test_a_bad_held_peak_time_constant_is_named(bad):
    with pytest.raises(ValueError, match="held_peak"):
        DCEEController(held_peak=bad)


def _posterior_at(spread, curve=DRY.coefficients, n=4000, U=20.0, kappa=-0.1):
    """A posterior of ``n`` equally weighted particles on one curve whose front slips
    have standard deviation ``spread`` about ``kappa``."""
    from dcee_abs.estimation.particles import ParticleSet
    from dcee_abs.estimation.rpf import Posterior
    rng = np.random.default_rng(3)
    k = kappa + spread * rng.standard_normal(n)
    v = np.tile(np.array([U, 0.0, U / VEH.R, *curve]), (n, 1))
    v[:, 1] = U * (1 + k) / VEH.R
    w = np.full(n, 1.0 / n)
    return Posterior(v, w, ParticleSet(v, np.log(w)))


def test_the_posterior_reports_its_front_slip_spread():
    for spread in (0.0, 0.003, 0.02):
        post = _posterior_at(spread)
        assert post.front_slip_std(VEH.R) == pytest.approx(spread, rel=0.03, abs=1e-12)


def test_the_held_share_follows_the_slip_spread_through_its_low_pass():
    """The share is held_peak_share of the posterior mean's curve at the spread, which
    a step in the spread reaches through a first-order low-pass: 63 % of the way after
    one time constant (50 periods of 1 ms)."""
    from dcee_abs.road.tyre import held_peak_share
    sharp = (21.4613, 1.84502, 1.14154, -14.6381)
    from dcee_abs.control.dcee import HELD_PEAK_TIME
    c = DCEEController(particles=200, held_peak=HELD_PEAK_TIME)
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0)))
    assert c._held_share(_posterior_at(0.0, sharp)) == 1.0      # (the first spread: none)
    step = 0.01
    for _ in range(50):
        share = c._held_share(_posterior_at(step, sharp))
    assert c._slip_spread == pytest.approx(step * (1 - (1 - 0.02) ** 50), rel=0.03)
    assert share == pytest.approx(held_peak_share(sharp[0], sharp[1], sharp[3],
                                                  c._slip_spread), rel=1e-9)


def test_by_default_dcee_aims_at_the_whole_peak():
    c = _ready()
    assert c._held_share(_posterior_at(0.02)) == 1.0
    assert c.diagnostics["held_share"] == 1.0


def test_settled_floors_reach_the_filter_and_are_off_in_the_papers_settings():
    from dcee_abs.control.dcee import (DEFAULT_RELATIVE_ROUGHENING, DEFAULT_ROUGHENING,
                                       DEFAULT_SETTLED_RELATIVE_ROUGHENING,
                                       DEFAULT_SETTLED_ROUGHENING, PAPER_SETTINGS)
    # the defaults: both D floors halved once settled, 0.5 s
    c = _ready()
    reg, settled = c.filter.regulariser, c.filter.settled_regulariser
    assert reg.floor == DEFAULT_ROUGHENING and reg.relative_floor == DEFAULT_RELATIVE_ROUGHENING
    assert settled.floor == DEFAULT_SETTLED_ROUGHENING
    assert settled.relative_floor == DEFAULT_SETTLED_RELATIVE_ROUGHENING
    assert settled.floor[5] == DEFAULT_ROUGHENING[5] / 2
    assert settled.relative_floor[5] == DEFAULT_RELATIVE_ROUGHENING[5] / 2
    assert c.filter._settle_steps == 500 and "settled after 0.5 s" in c.describe()
    # never settled: the first floors throughout
    for off in (_ready(settle_time=None), _ready(**PAPER_SETTINGS)):
        assert off.filter.settled_regulariser is None and "settled" not in off.describe()
    # given floors and time; None is no floor once settled
    c = _ready(settled_roughening=None, settle_time=0.2)
    assert c.filter.settled_regulariser.floor is None
    assert c.filter.settled_regulariser.relative_floor == DEFAULT_SETTLED_RELATIVE_ROUGHENING
    assert c.filter._settle_steps == 200 and "settled after 0.2 s" in c.describe()
    for bad in (float("nan"), -0.1, True):
        with pytest.raises(ValueError, match="settle_time"):
            DCEEController(settle_time=bad)
