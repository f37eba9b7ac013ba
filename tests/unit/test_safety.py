"""The lock guard: release before lock, a floor, a fallback when the controller stalls."""

import numpy as np
import pytest

from dcee_abs import make_controller, simulate
from dcee_abs.control.base import ControlContext, Measurement
from dcee_abs.control.safety import LockGuard, SlipSeeker
from dcee_abs.control.signals import SpeedConditioner
from dcee_abs.vehicle.actuator import HydraulicBrake
from dcee_abs.vehicle import VehicleParams

VEH = VehicleParams()


def guard():
    g = LockGuard()
    g.reset(ControlContext(VEH, 1e-3, 3000.0, np.random.default_rng(0)))
    return g


def meas(k, U, slip, u_prev):
    omega = U * (1 + slip) / VEH.R
    return Measurement(k, k * 1e-3, np.array([U, omega, U / VEH.R]), u_prev)


@pytest.mark.parametrize("told", [True, False])
def test_told_of_a_hydraulic_brake_the_guard_reads_the_torque_the_wheel_got(told):
    """The friction the wheel shows (eq. 6) is that of the brake's torque, not of the
    command: against a conditioner fed by an independent hydraulic brake (told), or by
    the command (not told); and a release begins at the torque the brake reached."""
    g = LockGuard(model_actuator=told)
    g.reset(ControlContext(VEH, 1e-3, 3000.0, np.random.default_rng(0), actuator="hydraulic"))
    sc, brake = SpeedConditioner(VEH, 1e-3), HydraulicBrake()
    brake.reset(1e-3, 3000.0)
    commands = [0.0] + [2000.0] * 100 + [0.0] * 3
    for k, u_prev in enumerate(commands):
        m = meas(k, 20.0, -0.05 if k < len(commands) - 1 else -0.6, u_prev)
        sc.update(m.y, (brake.apply(u_prev) if k > 0 else 0.0) if told else u_prev)
        g.apply(m, 0.0)
        assert g._sc.mu == pytest.approx(sc.mu, rel=1e-12, abs=1e-15)
    assert g.diagnostics["guard_release"] == 1.0      # the slip ran away at the end
    # 3 ms after the command fell to 0 the brake still holds most of its torque
    assert g._u_start == (pytest.approx(brake.torque) if told else 0.0)
    assert not told or brake.torque > 1500.0


def test_a_wheel_going_to_lock_is_released_and_then_reapplied_in_steps():
    g = guard()
    for k in range(60):                        # settle the filters at slip -0.05
        g.apply(meas(k, 20.0, -0.05, 1500.0), 1500.0)
    u = 2000.0
    for k in range(60, 120):                   # the slip runs away past 0.3
        u = g.apply(meas(k, 20.0, -0.6, 2000.0), 2500.0)
    assert g.diagnostics["guard_release"] == 1.0 and u <= 0.5 * 2000.0
    k = 120
    while g.diagnostics["guard_release"] == 1.0:   # recovered
        u = g.apply(meas(k, 20.0, -0.02, u), 2900.0)
        k += 1
    assert u <= 0.9 * 2000.0 + 1e-9            # not straight back to the old torque
    start = u
    for _ in range(50):                        # pressed against: it doubles in 0.1 s
        u = g.apply(meas(k, 20.0, -0.02, u), 2900.0)
        k += 1
    assert u == pytest.approx(2.0 ** 0.5 * start, rel=0.02)
    for _ in range(100):                       # not pressed against: it does not grow
        g.apply(meas(k, 20.0, -0.02, 500.0), 500.0)
        k += 1
    assert g.apply(meas(k, 20.0, -0.02, 500.0), 2900.0) == pytest.approx(u, rel=0.02)


@pytest.mark.parametrize("periods, grows", [(10, True), (40, True), (150, False)])
def test_below_15_kmh_the_ceiling_grows_only_where_a_wheel_spins_up_fast(periods, grows):
    """At 12.6 km/h a wheel at slip 0.8 is released.  Back within 0.1 s (a road that
    grips behind its peak) the ceiling still doubles while pressed; after a slow
    spin-up (ice) it stays: the slip noise there hides a peak at 0.02."""
    g = guard()
    for k in range(60):
        g.apply(meas(k, 3.5, -0.05, 1500.0), 1500.0)
    k, start = 60, None
    while start is None or k < start + periods:
        g.apply(meas(k, 3.5, -0.8, 2000.0), 2500.0)
        if start is None and g.diagnostics["guard_release"] == 1.0:
            start = k
        k += 1
    u = 0.0
    while g.diagnostics["guard_release"] == 1.0:
        u = g.apply(meas(k, 3.5, -0.02, u), 2900.0)
        k += 1
    assert u == pytest.approx(0.9 * 2000.0)           # the ceiling's start
    for j in range(k, k + 300):
        u = g.apply(meas(j, 3.5, -0.02, u), 2900.0)
    assert u == (2900.0 if grows else pytest.approx(0.9 * 2000.0))
    assert g.diagnostics["guard_lessons"] == 0.0      # no release here showed the peak
    k += 300
    for j in range(k, k + 1000):                      # a second after the slow release
        u = g.apply(meas(j, 3.5, -0.02, u), 2900.0)
    assert u == 2900.0                                # it is forgotten, as a lesson is


def wheel_on_curve(g, k, curve, omega, u, ask, U=20.0, released=True):
    """The front wheel on ``curve`` (the wheel equation at constant body speed, exact
    measurements), the guard given ``ask`` [N m] each period, until its release state
    is no longer ``not released`` (``released``: until a release ends; False: until one
    begins); returns the period after, the guard's last torque and the wheel speed."""
    from dcee_abs.road._kernels import magic_formula_ufunc
    Fz = VEH.static_axle_loads[0] / 2
    while k <= 5000:
        kappa = omega * VEH.R / U - 1.0
        y = np.array([U, omega, U / VEH.R])
        u = g.apply(Measurement(k, k * 1e-3, y, u), ask)
        k += 1
        if (g.diagnostics["guard_release"] == 1.0) != released:
            break
        mu = -float(magic_formula_ufunc(kappa, *curve))          # (braking: kappa < 0)
        omega += 1e-3 * (mu * Fz * VEH.R - u) / VEH.I_w
    return k, u, omega


def ice_spin_up(g, k, curve=(24.9, 1.96, 0.083, -7.3), slip0=-0.35, U=20.0):
    """A front wheel released at ``slip0`` spinning up on a sharp ice curve; returns the
    period after the release ended and the guard's last torque."""
    k, u, _ = wheel_on_curve(g, k, curve, U * (1 + slip0) / VEH.R, 0.0, 3000.0, U)
    return k, u


def test_a_slow_spin_up_teaches_where_the_peak_is_and_what_torque_the_tyre_carries():
    g = guard()
    for k in range(60):                        # the wheel runs away on ice
        g.apply(meas(k, 20.0, -0.02 - 0.006 * k, 2000.0), 2000.0)
    assert g.diagnostics["guard_release"] == 1.0
    k, u = ice_spin_up(g, 60)
    assert 60 + 100 < k < 5000                 # a slow spin-up: over 0.1 s
    assert g.diagnostics["guard_lessons"] == 1.0
    peak_torque = 0.083 * VEH.static_axle_loads[0] / 2 * VEH.R
    assert u <= 1.3 * peak_torque              # re-applied near what the tyre carried
    # the peak is now known to lie below slip 0.05: a slip of 0.15 is a lock
    for j in range(k, k + 40):
        g.apply(meas(j, 20.0, -0.15, u), u)
    assert g.diagnostics["guard_release"] == 1.0


def learnt_on_ice():
    """A guard that released a wheel driven to slip -0.37 and watched it spin up on
    a sharp ice curve; with the period after the release and its last torque."""
    g = guard()
    for k in range(60):
        g.apply(meas(k, 20.0, -0.02 - 0.006 * k, 2000.0), 2000.0)
    return (g, *ice_spin_up(g, 60))


def test_what_was_learnt_on_ice_is_forgotten_when_the_road_grips():
    g, k, u = learnt_on_ice()
    # dry: the wheel carries 1500 N m at a slip of 0.05 (a friction near 1.1)
    for j in range(k, k + 300):
        u = g.apply(meas(j, 20.0, -0.05, 1500.0), 2900.0)
    assert u == 2900.0                          # no ceiling left
    for j in range(k + 300, k + 340):           # and slip 0.15 is dry's working range
        g.apply(meas(j, 20.0, -0.15, 1500.0), 1500.0)
    assert g.diagnostics["guard_release"] == 0.0
    assert g.diagnostics["guard_gripped"] == 1.0   # counted once: the road changed


def test_a_peak_forgotten_by_age_is_no_road_change():
    g, k, u = learnt_on_ice()
    assert g.diagnostics["guard_lessons"] >= 1.0
    for j in range(k, k + 1500):                # 1.5 s on the ice's own friction
        g.apply(meas(j, 20.0, -0.02, 100.0), 100.0)
    assert g.diagnostics["guard_gripped"] == 0.0


def test_a_peak_forgotten_by_age_leaves_the_last_release_s_ceiling():
    """A second after the lesson its peak is forgotten, not the ceiling of the release:
    a full ask is still held to it (before 0.9.11 the ceiling went with the peak, and
    on a D = 0.07 curve DCEE's +400 N m a period then reached 3000 N m within 7 ms)."""
    g, k, u = learnt_on_ice()
    ceiling = g._ceiling
    assert np.isfinite(ceiling) and g.diagnostics["guard_lessons"] >= 1.0
    for j in range(k, k + 1500):                # 1.5 s on the ice, not pressing on it
        g.apply(meas(j, 20.0, -0.02, 0.5 * ceiling), 0.5 * ceiling)
    assert not np.isfinite(g._peak_seen_t)      # (the premise: the peak was forgotten)
    assert g.apply(meas(k + 1500, 20.0, -0.02, 0.5 * ceiling), 3000.0) <= ceiling + 1e-9


def test_a_better_road_is_told_after_a_peak_forgotten_by_age():
    """The friction a lesson showed outlives its peak's slip: 1.5 s after the lesson on
    ice a wheel that carries 1500 N m at slip 0.05 is a better road, counted as such
    (DCEE resets its filter on it), and the ceiling goes."""
    g, k, u = learnt_on_ice()
    for j in range(k, k + 1500):                # the ice's own friction, then forgotten
        u = g.apply(meas(j, 20.0, -0.02, 100.0), 100.0)
    assert not np.isfinite(g._peak_seen_t)
    k += 1500
    for j in range(k, k + 300):                 # dry
        u = g.apply(meas(j, 20.0, -0.05, 1500.0), 2900.0)
    assert g.diagnostics["guard_gripped"] == 1.0 and u == 2900.0


def run_away(g, k, curve, torque, slip0=-0.02, U=20.0):
    """The front wheel braked at ``torque`` [N m] on ``curve`` from ``slip0`` until the
    guard releases it; returns the period and the slip reached."""
    k, _, omega = wheel_on_curve(g, k, curve, U * (1 + slip0) / VEH.R, torque, torque, U,
                                 released=False)
    return k, omega * VEH.R / U - 1.0


SHARP = (9.23, 1.99, 0.626, -9.24)     # a world curve collapsing past a peak at slip 0.06


def test_a_slow_spin_up_behind_a_collapsed_peak_is_no_lesson_of_the_road_s_friction():
    """On a curve that collapses behind its peak the wheel spins up slowly, reading a
    friction far below the peak; the road's peak friction is at least what the wheel
    showed braked before, so a re-apply that shows less than that is no better road
    (0.9.27: from such a spin-up the guard took 0.08-0.19 for the peak of a 0.63 road,
    its grips-better fired on every re-apply, and DCEE reset its filter each time)."""
    g = guard()
    for k in range(300):                        # braked near the peak for 0.3 s
        g.apply(meas(k, 20.0, -0.05, 900.0), 900.0)
    braked = g._sc.mu
    assert braked > 0.5                         # (the premise: it showed that much)
    k, slip = run_away(g, 300, SHARP, 1400.0, slip0=-0.05)
    k, u = ice_spin_up(g, k, curve=SHARP, slip0=slip)
    assert g.diagnostics["guard_lessons"] >= 1.0
    for j in range(k, k + 300):                 # re-applied as braked before
        g.apply(meas(j, 20.0, -0.04, 900.0), 2900.0)
    assert g._sc.mu > 2.0 * g._mu_max + 0.1     # (the premise: more than twice the spin-up's)
    assert g.diagnostics["guard_gripped"] == 0.0


def test_a_torque_step_s_transient_is_not_taken_for_the_road_s_friction():
    """A stop that starts on ice with a step to 3000 N m: before the wheel's measured
    deceleration catches up, the friction estimate reads about 0.3 for some 10 ms (0.5
    in a DCEE run on the campaigns' ice, 0.9.28 by hand).  That is no friction the road
    carries, so a wet road after the spin-up is a better road."""
    g = guard()
    ice = (7.07, 1.36, 0.0683, -5.41)           # a flat world ice curve
    k, slip = run_away(g, 0, ice, 3000.0, slip0=0.0)
    assert k < 30 and g._sc.mu > 0.3            # (the premise: a quick runaway, the transient)
    k, u = ice_spin_up(g, k, curve=ice, slip0=slip)
    assert g.diagnostics["guard_lessons"] >= 1.0
    for j in range(k, k + 300):                 # wet: 0.6 at a slip of 0.05
        u = g.apply(meas(j, 20.0, -0.05, 900.0), 2900.0)
    assert g._sc.mu < 2.0 * 0.3 + 0.1
    assert g.diagnostics["guard_gripped"] == 1.0


def test_a_release_begun_at_no_torque_reapplies_up_to_what_the_tyre_carried():
    """A wheel deep in slip after the controller had already cut its torque: the
    release begins at 0 N m, and its ceiling starts at the torque the tyre showed while
    the wheel spun up, not at the floor (before 0.9.11 it started
    at the floor, 41 N m, and from ice to dry after 15 m took half a second to reach
    dry's torque: 1.164 of the oracle's distance)."""
    g = guard()
    for k in range(60):                         # no torque, the slip deepening
        g.apply(meas(k, 20.0, -0.02 - 0.006 * k, 0.0), 0.0)
    assert g.diagnostics["guard_release"] == 1.0 and g._u_start == 0.0
    k, u = ice_spin_up(g, 60, curve=(12.0, 1.5, 0.1, 0.5), slip0=-0.4)   # the campaigns' ice
    carried = g._mu_max * VEH.R * g._sc.load_at_friction(g._mu_max)
    assert carried > 2.0 * g._floor             # (the premise: the tyre showed grip)
    assert g._ceiling == pytest.approx(carried, rel=1e-12)


def test_a_peak_shown_past_a_slip_of_0_15_starts_no_release_in_the_stable_range():
    """On a flat ice curve (peak friction 0.068 at slip 0.145) a release from slip 0.5
    shows its peak well past 0.05 (about 0.13: the 10 Hz friction estimate lags the
    spin-up): the next release begins at twice that slip, not at twice 0.05 (before
    0.9.11 every lesson was taken below the floor's 0.05, and the guard released this
    wheel at 0.1, short of its peak); the floor still acts only below 0.05."""
    g = guard()
    for k in range(60):
        g.apply(meas(k, 20.0, -0.02 - 0.006 * k, 2000.0), 2000.0)
    k, u = ice_spin_up(g, 60, curve=(7.07, 1.36, 0.0683, -5.41), slip0=-0.5)
    assert g.diagnostics["guard_lessons"] == 1.0
    assert 0.1 < g._shown_slip <= 0.145
    assert g._start_slip == pytest.approx(min(0.3, 2 * g._shown_slip))
    assert g._peak_slip == pytest.approx(0.05)
    for j in range(k, k + 40):                  # slip 0.15: near the peak, no release
        g.apply(meas(j, 20.0, -0.15, u), u)
    assert g.diagnostics["guard_releases"] == 1.0


@pytest.mark.parametrize("U, slip, released", [
    (20.0, -0.13, True),       # a release begins at 0.1 here
    (5.0, -0.13, False),       # ... but not within five sigma of a slow wheel's noise
    (3.0, -0.4, False),        # below 15 km/h only a locked wheel is released
    (3.0, -0.8, True),
    (1.5, -0.95, True),        # down to 1 m/s (min_speed) a locked wheel is released
    (1.5, -0.45, False),       # ... only a locked one
    (0.9, -0.95, False),       # below min_speed none
])
def test_where_a_release_begins(U, slip, released):
    g = LockGuard(slip_release=0.1)
    g.reset(ControlContext(VEH, 1e-3, 3000.0, np.random.default_rng(0)))
    for k in range(80):
        g.apply(meas(k, U, slip, 500.0), 500.0)
    assert (g.diagnostics["guard_releases"] > 0) == released


def test_a_noisier_slip_asks_more_slip_before_a_release():
    """``noise`` (the measured slip's standard deviation over the data sheet's, from the
    fault handling) widens the noise bound ``slip_noise_speed / U``: at 1.5 m/s a slip
    of 0.6 is past 0.53 and released, but within twice that it is noise."""
    for noise, released in ((1.0, True), (0.5, True), (2.0, False)):
        g = guard()
        for k in range(80):
            g.apply(meas(k, 1.5, -0.6, 500.0), 500.0, noise=noise)
        assert (g.diagnostics["guard_releases"] > 0) == released, noise


class FullTorqueBehindTheGuard:
    """The worst controller there is, always asking for the most torque, behind the guard."""

    name = "full+guard"

    def reset(self, context):
        self.guard = LockGuard()
        self.guard.reset(context)
        self.u_max = context.u_max

    def step(self, measurement):
        return self.guard.apply(measurement, self.u_max)


@pytest.mark.parametrize("road", ["dry", "wet", "snow", "12,1.5,0.1,0.5"])
def test_the_guard_alone_makes_full_torque_an_abs(road):
    """R13-H asks an ABS for an adhesion utilisation of 0.75 at least: within 1/0.75 of
    the bound, and no lock."""
    m = simulate(FullTorqueBehindTheGuard(), road, 20.0, seed=0).metrics
    assert m.stopped and m.wheel_lock_longest_s <= 0.1
    assert m.distance_ratio <= 1.0 / 0.75


def test_the_floor_and_the_fallback_keep_braking():
    g = guard()
    floor = VEH.R * 0.03 * VEH.static_axle_loads[0] / 2
    u = [g.apply(meas(k, 10.0, -0.02, 0.0), 0.0) for k in range(400)]
    assert min(u) >= floor - 1e-9
    assert g.diagnostics["guard_fallback"] == 1.0 and u[-1] > floor  # stalled: slip law


def test_a_controller_that_declares_its_estimate_lost_gets_the_fallback_at_once():
    """Told ``lost``, the guard brakes on the slip law from the first period, whatever
    the controller asks: the same torque for an ask of 0 and of 3000 N m, above the
    floor (the wheel rolls at slip -0.02, short of the law's -0.06)."""
    ends = []
    for ask in (0.0, 3000.0):
        g = guard()
        u = [g.apply(meas(k, 10.0, -0.02, 0.0), ask, lost=True) for k in range(50)]
        assert g.diagnostics["guard_fallback"] == 1.0
        ends.append(u[-1])
    floor = VEH.R * 0.03 * VEH.static_axle_loads[0] / 2
    assert ends[0] == pytest.approx(ends[1], rel=1e-12)
    assert floor < ends[0] < 3000.0
    g = guard()                                   # not lost: a full ask goes through
    assert g.apply(meas(0, 10.0, -0.02, 0.0), 3000.0) == 3000.0


def test_dcee_brakes_on_the_fallback_while_its_filter_is_lost():
    """A filter that says it is lost at every step (its monitor made so): from 0.2 s
    (``LOST_FALLBACK_TIME``) DCEE brakes on the guard's fallback, whatever its own
    choice, to the stop, without lock. Before 0.9.4 DCEE then asked 0 with bursts
    every 50-70 ms, and two of three dry seeds did not stop.

    (Up to 0.9.25 this took DCEE not told of its slow brake, whose filter was lost for
    most of a dry stop. How long it is lost there turned on rounding: seed 0 was lost
    for 4-10 % of the stop on an AVX-512 machine. The real case stays below.)"""
    from dcee_abs.control.dcee import LOST_FALLBACK_TIME, DCEEController
    from dcee_abs.estimation.health import LostMonitor

    class AlwaysLost(LostMonitor):
        def update(self, best_log_likelihood, components):
            self.lost = True
            return True

    class LostDCEE(DCEEController):
        def reset(self, context):
            super().reset(context)
            self.filter.health = AlwaysLost()

    used = {}
    for seek in (None, SlipSeeker()):
        r = simulate(LostDCEE(guard=LockGuard(fallback_seek=seek)), "dry", 20.0, seed=0,
                     actuator="hydraulic")
        s = r.signals
        assert (s["est_diag_lost"][1:] > 0).all()                   # (the premise)
        assert r.metrics.stopped and r.metrics.wheel_lock_longest_s <= 0.1
        braking = (s["time"] > LOST_FALLBACK_TIME + 0.01) & (s["U"] > 2.0)  # (min_speed 1)
        on_fallback = s["ctrl_guard_fallback"][braking] > 0
        releasing = s["ctrl_guard_release"][braking] > 0
        assert (on_fallback | releasing).all()
        used[seek is None] = np.abs(s["Fx_front"][braking] / s["peak_front"][braking]).mean()
    # dry's peak is at a slip of 0.15: the default's fixed 0.04 leaves the tyre a third of
    # it (0.32, 3.5 times the bound); the seeker (opt-in) 0.79 with this brake, whose lag
    # the slip law follows less well (0.93 with the ideal brake)
    assert used[False] > 0.7
    m = simulate(DCEEController(model_actuator=False), "dry", 20.0, seed=0,
                 actuator="hydraulic").metrics
    assert m.stopped and m.wheel_lock_longest_s <= 0.1


def test_dcee_with_the_guard_never_locks_on_ice():
    from dcee_abs.control.dcee import DCEEController
    off = simulate(DCEEController(), "12,1.5,0.1,0.5", 8.0, seed=0).metrics
    on = simulate(DCEEController(guard=True), "12,1.5,0.1,0.5", 8.0, seed=0).metrics
    assert on.stopped and on.wheel_lock_longest_s <= 0.1
    assert on.wheel_lock_longest_s <= off.wheel_lock_longest_s


def release_and_recover(actuator, lead, rate=10.0, **kw):
    """A guard told of ``actuator`` (settings ``kw``): the wheel settles at slip -0.05,
    runs to -0.5 (a release), then recovers at ``rate`` [1/s] until the release ends;
    the measured slip at its end [-], and the torques it gave."""
    g = LockGuard(release_lead=lead, **kw)
    g.reset(ControlContext(VEH, 1e-3, 3000.0, np.random.default_rng(0), actuator=actuator))
    slips = [-0.05] * 60 + list(np.linspace(-0.07, -0.5, 22)) + [-0.5] * 5
    torques, k, u = [], 0, 1500.0
    for slip in slips:
        u = g.apply(meas(k, 20.0, slip, u), 2500.0)
        torques.append(u)
        k += 1
    assert g.diagnostics["guard_release"] == 1.0
    slip = -0.5
    while g.diagnostics["guard_release"] == 1.0 and slip < 0.0:
        slip += rate * 1e-3
        u = g.apply(meas(k, 20.0, slip, u), 2500.0)
        torques.append(u)
        k += 1
    return g._sc.kappa, torques


def test_against_a_lagging_brake_a_release_ends_one_brake_response_ahead():
    """The hydraulic preset's dead time and lag are 12 ms: recovering at 10 /s, the
    slip is predicted 0.12 ahead of the measured one, so the release ends near a
    measured -0.17 rather than inside -0.05; with the ideal brake the lead is nothing
    and every torque is the same as with no lead."""
    now, _ = release_and_recover("hydraulic", 0.0)
    ahead, _ = release_and_recover("hydraulic", 1.0)
    assert -0.05 < now < -0.03
    assert ahead == pytest.approx(-0.05 - 0.012 * 10.0, abs=0.02)
    assert release_and_recover("ideal", 0.0)[1] == release_and_recover("ideal", 2.0)[1]


def test_against_a_lagging_brake_a_release_holds_the_brake_once_the_wheel_spins_up():
    """``hold_lead``: recovering at 10 /s from -0.5, the slip is within -0.05 four leads
    (48 ms) ahead as soon as the conditioner sees the rate, so the release holds the
    torque the brake has reached where without the hold it halves the command each
    period; the ideal brake is never held."""
    g = LockGuard(release_lead=1.0)
    assert g.hold_lead == 4.0
    _, held = release_and_recover("hydraulic", 1.0)
    _, cut = release_and_recover("hydraulic", 1.0, hold_lead=0.0)
    n = len(cut)
    assert len(held) == n                    # the release ends on the same slip
    recovery = 60 + 22 + 5                   # (the index of its first period)
    assert max(cut[recovery:n - 1]) < 1.0    # cut to nothing
    # held within 15 ms of the recovery's start (the conditioner's lag), and from
    # there on within 5 % (the commands still in the dead time)
    assert held[-2] > 1000.0
    assert min(held[recovery + 15:n - 1]) > 0.95 * held[n - 2]
    assert max(held[recovery + 15:n - 1]) < 1.05 * held[n - 2]
    assert release_and_recover("ideal", 1.0)[1] == release_and_recover(
        "ideal", 1.0, hold_lead=0.0)[1]


def test_the_predicted_slip_is_eq_9_differentiated():
    """``kappa + lead (R domega/dt + (1 + kappa) a) / U`` by hand, and only while the
    slip recovers (a slip running away is not predicted further)."""
    g = LockGuard()
    g.reset(ControlContext(VEH, 1e-3, 3000.0, np.random.default_rng(0), actuator="hydraulic"))
    sc = g._sc
    sc.U, sc.kappa, sc.domega_f, sc.Fx = 15.0, -0.3, 200.0, -5000.0
    decel = 2.0 * 5000.0 / VEH.m
    rate = (VEH.R * 200.0 + 0.7 * decel) / 15.0
    assert g._predicted_slip(sc) == pytest.approx(-0.3 + 0.012 * rate, rel=1e-12)
    sc.domega_f = -400.0
    assert g._predicted_slip(sc) == -0.3


@pytest.mark.parametrize("kw", [{"slip_release": 0.1, "slip_recover": 0.2},
                                {"release_factor": 1.5}, {"fallback_slip": 0.1},
                                {"release_lead": -0.5}, {"release_lead": float("nan")},
                                {"hold_lead": -1.0}, {"hold_lead": float("inf")},
                                {"release_raise": 1.0}, {"release_raise": float("inf")},
                                {"release_slip_max": 0.0}, {"release_slip_max": 1.0}])
def test_bad_settings(kw):
    with pytest.raises(ValueError):
        LockGuard(**kw)


class _Scripted(LockGuard):
    """A guard whose record says a release, or a lesson, at a given step."""

    def __init__(self, at, key):
        super().__init__()
        self.at, self.key = at, key

    def apply(self, measurement, proposed, lost=False, noise=1.0):
        u = super().apply(measurement, proposed, lost, noise)
        if measurement.k >= self.at:
            self.diagnostics[self.key] = 1.0
        return u


@pytest.mark.parametrize("key, widens", [("guard_releases", False), ("guard_lessons", True)])
def test_dcee_widens_its_prior_on_a_lesson_of_the_guard_not_on_any_release(key, widens):
    from dcee_abs.control.dcee import DCEEController
    r = simulate(DCEEController(particles=300, wide_prior=True, guard=_Scripted(100, key)),
                 "dry", 20.0, seed=0, t_max=0.3)
    assert bool(r["est_diag_widened"][-1] == 1.0) is widens
    if widens:
        assert np.all(r["est_diag_widened"][:100] == 0.0)


def quick_release(g, k, slip=-0.31, U=20.0):
    """The wheel passes ``slip`` and is back at -0.02 within a few periods: a release in
    which the friction the wheel showed never rose (the stable side of a broad curve).
    Returns the period after it."""
    released = g.diagnostics["guard_releases"]
    while g.diagnostics["guard_releases"] == released:    # (through the speed filters)
        g.apply(meas(k, U, slip, 1500.0), 1500.0)
        k += 1
        assert k < 10_000
    while g.diagnostics["guard_release"] == 1.0:
        g.apply(meas(k, U, -0.02, 700.0), 1500.0)
        k += 1
    assert not np.isfinite(g._shown_slip)               # (the premise: no lesson)
    return k + 100


def settled(g, U=20.0):
    for k in range(60):
        g.apply(meas(k, U, -0.05, 1500.0), 1500.0)
    return 60


def test_two_releases_that_showed_no_peak_raise_the_release_slip_to_its_most():
    g = guard()
    k = settled(g)
    k = quick_release(g, k)
    assert g._start_slip == pytest.approx(0.3)          # one such release is no evidence
    k = quick_release(g, k)
    assert g._start_slip == pytest.approx(0.45)         # the second raises it by 1.5
    for j in range(k, k + 50):                          # slip 0.4: the stable side now
        g.apply(meas(j, 20.0, -0.4, 1500.0), 1500.0)
    assert g.diagnostics["guard_releases"] == 2.0
    k = quick_release(g, k + 50, slip=-0.46)
    assert g._start_slip == pytest.approx(0.5)          # at most release_slip_max
    k = quick_release(g, k, slip=-0.51)
    assert g._start_slip == pytest.approx(0.5)


def test_releases_further_apart_than_the_peak_memory_raise_nothing():
    g = guard()
    k = settled(g)
    k = quick_release(g, k)
    for j in range(k, k + 1100):                        # 1.1 s of quiet braking
        g.apply(meas(j, 20.0, -0.05, 1500.0), 1500.0)
    quick_release(g, k + 1100)
    assert g._start_slip == pytest.approx(0.3)


@pytest.mark.parametrize("kw", [{"release_raise": None}, {"release_slip_max": 0.2}])
def test_without_release_raise_or_room_for_it_the_release_slip_stays(kw):
    g = LockGuard(**kw)
    g.reset(ControlContext(VEH, 1e-3, 3000.0, np.random.default_rng(0)))
    k = settled(g)
    for _ in range(3):
        k = quick_release(g, k)
    assert g._start_slip == pytest.approx(0.3)


def test_a_lesson_at_a_slip_the_first_start_catches_takes_the_raise_back():
    g = guard()
    k = settled(g)
    k = quick_release(g, quick_release(g, k))
    assert g._start_slip == pytest.approx(0.45)
    for j in range(k, k + 60):                          # then the wheel runs away on ice
        g.apply(meas(j, 20.0, -0.02 - 0.008 * (j - k), 2000.0), 2000.0)
    assert g.diagnostics["guard_release"] == 1.0
    k, u = ice_spin_up(g, k + 60)
    assert g.diagnostics["guard_lessons"] == 1.0 and g._shown_slip < 0.15
    assert g._release_slip == pytest.approx(0.3)
    assert g._start_slip == pytest.approx(min(0.3, 2.0 * g._shown_slip))


def test_below_15_kmh_a_release_raises_nothing():
    g = guard()
    k = settled(g, U=4.0)
    for _ in range(3):
        k = quick_release(g, k, slip=-0.6, U=4.0)
    assert g._release_slip == pytest.approx(0.3)


@pytest.mark.parametrize("B, C, E", [(25.0, 1.9, -5.0), (10.695, 1.4, -3.5), (5.0, 1.4601, -10.3522),
                                     (12.0, 1.5, 0.5)])
def test_the_slip_seeker_finds_and_holds_a_peak(B, C, E):
    """Fed the friction of a Magic Formula curve at its slip (noise 0.01, the guard's
    estimate's), it climbs from 0.06 or comes down to the peak (slip 0.027 to 0.19)
    and stays within two steps of it, carrying 0.9 of the peak at least."""
    from dcee_abs.control.safety import SlipSeeker
    from dcee_abs.road.tyre import magic_formula, magic_formula_peak_slip
    rng = np.random.default_rng(0)
    seek = SlipSeeker()
    seek.restart(0.0, 0.06)
    slips = []
    for k in range(4000):
        t = k * 1e-3
        slip = seek.slip
        slips.append(slip)
        seek.update(t, float(magic_formula(slip, B, C, 1.0, E)) + 0.01 * rng.standard_normal())
    late = np.array(slips[1500:])
    peak = magic_formula_peak_slip(B, C, E)
    assert peak / seek.gain ** 2 <= np.median(late) <= peak * seek.gain ** 2
    assert np.mean(magic_formula(late, B, C, 1.0, E)) >= 0.9


def test_the_slip_seeker_refuses_what_cannot_seek():
    from dcee_abs.control.safety import SlipSeeker
    for bad in ({"interval": 0.0}, {"gain": 1.0}, {"limits": (0.2, 0.1)},
                {"limits": (0.0, 0.2)}, {"interval": float("inf")}):
        with pytest.raises(ValueError, match="SlipSeeker"):
            SlipSeeker(**bad)


def test_below_min_speed_a_lost_or_stalled_controller_gets_the_full_brake():
    """Below ``min_speed`` (1 m/s) ABS steps aside. A controller declared lost there, or
    one that has asked for less than the floor for ``stall_time``, gets ``u_max`` (the
    driver's pedal): the plant has no rolling resistance, and DCEE not told of its
    brake, lost and asking 0 at 0.9 m/s, once rolled on for good (dry, seed 3, 0.9.26
    by hand). A controller that asks for torque there keeps its own."""
    U = 0.9
    g = guard()
    assert g.apply(meas(0, U, -0.01, 0.0), 0.0, lost=True) == 3000.0
    g = guard()
    asked = [g.apply(meas(k, U, -0.01, 0.0), 0.0) for k in range(400)]
    assert asked[0] == 0.0 and asked[-1] == 3000.0        # stalled after stall_time
    assert 0.19 <= asked.index(3000.0) * 1e-3 <= 0.21
    g = guard()
    assert all(g.apply(meas(k, U, -0.01, 500.0), 500.0) == 500.0 for k in range(400))
