"""Dual Control for Exploration and Exploitation (Section IV), with the RPF inside.

Each control period, after the filter has taken the measurement ``y_k``:

1. ``M`` particles are drawn from the posterior by stratified resampling (one draw
   per period, shared by every action, so that actions are compared on the same
   particles);
2. for each torque increment ``tau`` of the action set, ``u = clip(u_{k-1} + tau,
   0, u_max)`` (eq. 23b-c) and every particle is predicted one period ahead with
   the double-corner model; its front braking force ``F^m = -mu(kappa^m) F_z^m``
   and the peak the road offers ``F*^m = D^m F_z^m`` (Section IV-B, per front
   tyre);
3. each predicted force ``F^j`` is a hypothetical measurement with standard
   deviation ``sigma_f`` (250 N); it reweights the ``M`` particles
   (``w_m|j ~ exp(-(F^m - F^j)^2 / 2 sigma_f^2)``), giving per hypothesis the
   means of ``F`` and ``F*`` and the variance of ``F - F*``; averaging over the
   hypotheses gives ``F_bar``, ``F*_bar`` (eqs. 25-26) and ``P`` (eq. 27);
4. the cost of eq. (24), ``|F_bar - F*_bar| + P`` ("literal": it adds N to N^2)
   or the unit-consistent ``(F_bar - F*_bar)^2 + P`` ("squared", Chen et al.),
   is minimised over the actions;
5. ``P`` of the chosen action goes to the filter's retrogressive trigger at the
   next measurement (Alg. 2).

Forces are per front tyre [N]; torque per front wheel [N m].
"""

from __future__ import annotations

import copy
import math
from typing import ClassVar

import numpy as np

from ..estimation import (DoubleCornerModel, GaussianKernelRegulariser, RegularizedParticleFilter,
                          StratifiedResampler, UniformPrior)
from ..errors import InputError
from ..estimation.health import EdgeMonitor
from ..estimation.model import STEP_RATIO_BELOW, check_substep_settings
from ..estimation.particles import COL
from ..estimation.prior import (LOW_FRICTION_PRIOR, PRIORS, WORLD_PRIOR, WORLD_PRIOR_E1,
                                MixturePrior, named_prior)
from ..estimation.rpf import check_particle_count, check_start_widen
from ..estimation.ring import RingHistory
from ..paper import DCEE_M, DCEE_SIGMA_F
from ..road._kernels import slip
from ..vehicle.actuator import IdealBrake, parse_actuator
from ..road.tyre import (U_FLOOR, friction_behind_peak, held_peak_share,
                         magic_formula_peak_slip)
from . import _kernels as kernels
from .fault_handling import NO_FAULT_RECORD, FaultHandler, fault_handler, ring_teeth
from .safety import LockGuard
from .signals import LowPassFilter
from .slip_law import slip_tracking_torque
from .base import ControlContext, Measurement

#: Torque increments per control period [N m], the default action set (see docs/dcee.md).
DEFAULT_ACTIONS = (-400.0, -100.0, -25.0, 0.0, 25.0, 100.0, 400.0)
#: Smallest regularisation jitter [U, omega_f, omega_r, B, C, D, E] (see docs/dcee.md).
DEFAULT_ROUGHENING = (0.0, 0.0, 0.0, 0.1, 0.01, 0.01, 0.1)
#: Floor in proportion to the mean of each component, the larger floor applying:
#: 1.5 % of the believed peak D (see docs/dcee.md).
DEFAULT_RELATIVE_ROUGHENING = (0.0, 0.0, 0.0, 0.0, 0.0, 0.015, 0.0)
#: The two floors once the belief has settled (``settle_time``): both D floors halved,
#: 0.005 absolute and 0.75 % relative (since 0.9.15; docs/robustness.md, "0.9.14").
DEFAULT_SETTLED_ROUGHENING = (0.0, 0.0, 0.0, 0.1, 0.01, 0.005, 0.1)
DEFAULT_SETTLED_RELATIVE_ROUGHENING = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0075, 0.0)
#: Time since the start, the last retrogressive reset and the last update at which
#: the filter was lost after which the belief counts as settled [s].
DEFAULT_SETTLE_TIME = 0.5
#: Force-gap reset: (relative gap (F*_bar - F_bar) / F*_bar, seconds it must last).
DEFAULT_GAP_RESET = (0.15, 0.05)
#: How long the belief must be held at the low-friction prior's sharp corner before
#: ``edge_widen`` takes the wide prior [s].
EDGE_TIME = 0.2
#: ``start_widen``: (resets [-], within the first seconds after the filter starts [s])
#: that take the wide prior (see docs/robustness.md, 0.9.25).
DEFAULT_START_WIDEN = (2, 0.5)
#: Prediction horizon: (fraction of the believed peak slip, most periods) (see
#: ``horizon_fraction``, docs/dcee.md).
DEFAULT_HORIZON = (0.25, 10)
#: Time constant of the low-pass on the posterior's slip spread that sets the held
#: peak (``held_peak``; off by default, measured in docs/robustness.md) [s].
HELD_PEAK_TIME = 0.05


#: The settings that make :class:`DCEEController` the paper's controller: no lock
#: guard and no wide prior (``dcee-abs reproduce`` runs it so).  The defaults add
#: both since 0.9.0 (``docs/robustness.md``: off the paper's roads the paper's
#: controller held wheels locked for seconds).
PAPER_SETTINGS = {"guard": False, "wide_prior": False, "horizon_fraction": 0.0,
                  "brake_horizon": False, "reached_torque": False, "low_friction_prior": False,
                  "held_peak": None, "settle_time": None, "low_speed_ceiling": False,
                  "collapse_ceiling": False, "edge_widen": False, "start_widen": False}
#: Speed above which the told brake's lag extends the prediction horizon [m/s] (15 km/h;
#: below it the wheel's time constant is so short that predicting 12 ms took most of
#: the 1 ms budget, and the stop has less than a metre to go on dry).
BRAKE_HORIZON_SPEED = 15.0 / 3.6
#: Time the filter must have been lost before the guard brakes on its own [s].
LOST_FALLBACK_TIME = 0.2
#: Measured rear slip past which the four-wheel rear torque is released [-].
REAR_RELEASE_SLIP = 0.2
#: The low-speed ceiling (``low_speed_ceiling``): (share of the torque that holds the
#: believed peak [-], speed under which it applies [m/s]) (see docs/reliability.md, 0.9.19).
DEFAULT_LOW_SPEED_CEILING = (0.98, 6.5)
#: The collapse ceiling (``collapse_ceiling``): (share of the torque that holds the
#: believed peak [-], share of its peak friction the believed curve keeps at twice its
#: peak slip under which it applies [-]) (see docs/robustness.md, 0.9.21).
DEFAULT_COLLAPSE_CEILING = (1.05, 0.75)
#: Multiple of the believed peak slip at which ``collapse_ceiling`` reads the curve [-].
COLLAPSE_SLIP_FACTOR = 2.0


def _checked_ceiling(name: str, value, second: str, rule: str, ok) -> tuple[float, float]:
    """A ceiling ``(share, second)`` checked: the share in (0, 2], ``ok(second)`` true;
    ``name``, ``second`` and ``rule`` word the message."""
    try:
        share, other = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} {value!r} must be (share, {second}), True, False "
                         "or None") from None
    if not (0 < share <= 2 and ok(other)):
        raise ValueError(f"{name} {value!r}: the share must be in (0, 2] and the {rule}")
    return share, other


def _regulariser(floor, relative_floor) -> GaussianKernelRegulariser:
    """The filter's kernel jitter with these floors (None or empty: the plain ``h_opt``)."""
    def floors(x):
        return None if x is None or len(x) == 0 else tuple(float(v) for v in x)
    return GaussianKernelRegulariser(floor=floors(floor), relative_floor=floors(relative_floor))


class DCEEController:
    """The paper's DCEE brake controller.

    Parameters
    ----------
    particles : int
        Particles of the inner RPF.
    actions : sequence of float
        Torque increments per period [N m] (the set T of eq. 23c).
    M : int
        Particles drawn for the predicted observations (paper: 40).
    sigma_f : float
        Standard deviation of a hypothetical force measurement [N] (paper: 250).
    cost : {"squared", "literal"}
        ``(F_bar - F*_bar)^2 + P`` or the paper's printed ``|F_bar - F*_bar| + P``.
    retrogressive : bool
        Retrogressive resampling on (default) or off.
    trigger : {"peak-force", "innovation"}
        Its trigger: the paper's test on this controller's ``P`` or the
        innovation test (see :mod:`dcee_abs.estimation.retrogressive`).
    roughening : tuple of 7 floats or None
        Smallest jitter standard deviation of the filter's regularisation per
        component (units of ``[U, omega_f, omega_r, B, C, D, E]``), or None for
        the paper's pure ``h_opt`` kernel.
    relative_roughening : tuple of 7 floats or None
        A further floor, in proportion to each component's mean over the
        particles (default: 1.5 % on D); the larger floor applies.  None: off.
    settled_roughening, settled_relative_roughening : tuple of 7 floats or None
        The two floors, as ``roughening`` and ``relative_roughening``, once the
        filter's belief has settled: ``settle_time`` after the start, the last
        retrogressive reset and the last update at which it was lost (see
        :class:`~dcee_abs.estimation.RegularizedParticleFilter`'s
        ``settled_regulariser``).  Default (since 0.9.15): both D floors halved,
        0.005 and 0.75 % (world60 over the oracle 1.0411 / 1.1757 / 1.3958 against
        1.0486 / 1.1592 / 1.4171 without, ice and the changes better too;
        ``docs/robustness.md``).  None: no such floor once settled.
    settle_time : float or None
        That time [s] (default 0.5).  None: the belief never counts as settled and
        the first two floors apply throughout (the defaults before 0.9.15; off in
        :data:`PAPER_SETTINGS`).
    keep_force_sign : bool
        The filter keeps only tyre curves whose force brakes at every slip up to
        a locked wheel (``RegularizedParticleFilter(keep_force_sign=...)``; every
        ``E <= 1`` does, the paper's prior reaches ``E = 2``).  Off by default
        (the paper's filter): measured at 0.9.17 it helped on the sharpest world
        curves, not on the world in sum, and cost 0.2 % on the paper's roads
        (``docs/robustness.md``).
    edge_widen : bool
        The filter takes its wide prior, as if lost, once its belief has been held
        for 0.2 s at the low-friction prior's stiff, sharp corner
        (:class:`~dcee_abs.estimation.health.EdgeMonitor`; the belief of a sharp
        curve that differs from the right one by 0.02 of friction at the held slip).
        The monitor's lines (B > 21, C > 1.5, D > 0.40) are those of the default
        priors: the paper's box and
        :data:`~dcee_abs.estimation.prior.LOW_FRICTION_PRIOR`.  On by default since
        0.9.24 (opt-in at 0.9.23; measured in ``docs/robustness.md``); it acts only
        where the filter has both a low-friction and a wide prior, so not with
        :data:`PAPER_SETTINGS` (which turns it off) nor with four brakes.
    start_widen : (int, float) or bool
        ``(n, T)``: within the first ``T`` seconds [s] after the filter starts (the
        stop's first measurement, or a restart when the fault handling finds a
        bias), ``n`` [-] retrogressive resets already take the wide prior, where after that it
        takes four in a second (``RegularizedParticleFilter(start_widen=...)``).
        True (the default since 0.9.25): :data:`DEFAULT_START_WIDEN`; False: only
        the four (:data:`PAPER_SETTINGS`, which has no wide prior anyway).  On a
        curve the paper's box cannot hold (C near 2, peaking at a slip of 0.025)
        the first 0.4 s went on four or five resets before the wide prior came;
        on the paper's roads and after a change of road no two resets come that
        early.  Not while the low-friction prior is about to be taken (measured
        in ``docs/robustness.md``, 0.9.25).
    gap_reset : (float, float) or None
        ``(g, T)``: when the chosen action's predicted force stays below its
        predicted peak by more than the fraction ``g`` for ``T`` seconds, the
        filter's belief about the peak must be wrong (near the optimum the gap is
        a fraction of a percent), and retrogressive resampling is requested.  It
        catches a road change that leaves the wheel speeds unsurprised (the
        controller backs the torque off at once), which the innovation test
        misses.  Not before 0.1 s, nor within 0.1 s of a reset; once per gap:
        the gap must close before it fires again (a reset that did not close it
        is not repeated; 0.9.2: on the sharp icy curve below 4 m/s, where the
        filter cannot learn the curve again, it fired every 0.1 s for 20 s, each
        time drawing the parameters from the whole prior); not counted while
        most drawn particles have the wheel behind a peak where their friction has
        collapsed below half of ``D`` (there the gap is the wheel spinning up, and
        0.9.3: on the sharp C = 2 world curve a reset every few tenths of a second
        from 6 m/s down threw the right curve away for the prior's); off with
        retrogressive resampling.  None: off.
    step_ratio : float
        The filter model's longest sub-step in units of the wheel time constant
        below ``step_ratio_below`` (see :class:`~dcee_abs.estimation.DoubleCornerModel`;
        2 by default).
    step_ratio_below : float
        The speed under which ``step_ratio`` applies [m/s] (default
        :data:`~dcee_abs.estimation.model.STEP_RATIO_BELOW`, 5; 1 until 0.9.22;
        ``inf``: at every speed).
    prior : UniformPrior, MixturePrior, str or None
        The inner filter's prior, or its name in
        :data:`~dcee_abs.estimation.prior.NAMED_PRIORS` ("paper", "world",
        "mixed") (default: the paper's, Section V; see
        :class:`~dcee_abs.estimation.UniformPrior`;
        :data:`~dcee_abs.estimation.prior.MIXED_PRIOR` reaches SPEC 11's world
        from the first step, ``docs/robustness.md``).
    wide_prior : UniformPrior, MixturePrior, bool or None
        The filter's prior for when it finds itself lost (see
        :class:`~dcee_abs.estimation.RegularizedParticleFilter`; True:
        :data:`~dcee_abs.estimation.prior.WORLD_PRIOR`).  False: the filter
        only watches (the paper's controller, :data:`PAPER_SETTINGS`).  None
        (the default since 0.9.0): with the front brakes only
        :data:`~dcee_abs.estimation.prior.WORLD_PRIOR_E1`, the world box with
        SPEC 11's ``E <= 1`` (since 0.9.18; before, ``WORLD_PRIOR``, whose ``E``
        reaches the paper's 2 and whose curves turning to a forward force the
        filter took on sharp curves: ``docs/robustness.md``, 0.9.17-0.9.18),
        off with all four, where the filter declared itself lost on dry in
        every seed and the widened filter cost up to 1.80 of the four-wheel
        bound (by hand, 0.9.0; ``docs/four_wheel.md``).  With the guard, a
        release in which the spinning-up wheel showed where its peak is (the
        guard's ``guard_lessons``) widens it too; a short release does not
        (0.9.0: on wet and snow such a release, from DCEE's first overshoot,
        widened it and cost up to 1 %).
    low_friction_prior : UniformPrior, MixturePrior, bool or None
        The filter's prior once its estimate has shown low friction (``E[D]``
        under 0.45 for 0.1 s; see
        :class:`~dcee_abs.estimation.RegularizedParticleFilter`).  None (the
        default since 0.9.7):
        :data:`~dcee_abs.estimation.prior.LOW_FRICTION_PRIOR` (B up to 60 at low
        D) with the front brakes only, as the wide prior (not measured with
        four); True: that prior with any brakes; a prior: that one; False: off
        (the paper's controller, :data:`PAPER_SETTINGS`).  Measured in
        ``docs/tyres.md``: on the sedan tyre at a quarter of its grip the
        loaded tyre's B is about 51, beyond the paper's 21.
    model_actuator : bool
        Predict through the brake the controller is told of
        (``ControlContext.actuator``; default on, as an ECU knows its brake):
        each candidate torque goes through that actuator's present state, and
        the filter is given the torque it predicts the wheel got.  A command
        reaches the wheel only after the dead time, so each candidate is judged
        by the torque it gives in the first period it arrives (one period
        ahead, as eq. 23, with that torque; with the brake horizon, the torque
        it reaches after the brake's lag: ``reached_torque``).  And the
        increments of eq. (23b) are added to the torque the brake has reached
        (its lag's state), not to
        the last command, which a slow brake may be far behind (anti-windup:
        measured in ``docs/reliability.md``).  With the ideal brake both are
        the paper's controller, to the bit.  Off: the command is taken as the
        torque, as in the paper, whatever the brake.
    guard : LockGuard, bool or None
        The safety layer between DCEE's choice and the brake
        (:class:`~dcee_abs.control.safety.LockGuard`; True, the default since
        0.9.0: its defaults, told of the brake when DCEE is, ``model_actuator``;
        False or None: none, the paper's controller, :data:`PAPER_SETTINGS`).
        While the inner filter has been lost for :data:`LOST_FALLBACK_TIME` DCEE
        tells the guard so, and the guard brakes on its fallback's slip law
        (0.9.4, front brakes only; ``docs/reliability.md``).  When the guard sees
        the wheel carry well over the peak it had learnt (``guard_gripped``: the
        road got better) DCEE asks its filter for a retrogressive reset (0.9.9:
        from ice to dry after 15 m the belief had followed the torque up, its
        peak never far above the force the tyre carried, and took 1.3 s to reach
        dry's torque; with retrogressive resampling only).  Measured with the
        wide prior on SPEC 11's world (``docs/robustness.md``: no lock over
        0.1 s, where the paper's controller held wheels locked for seconds)
        and on four wheels (``docs/four_wheel.md``).
    fault_handling : FaultHandler, bool
        Sensor checks and the braking fallback
        (:class:`~dcee_abs.control.fault_handling.FaultHandler`; True, the
        default: its defaults; False: none, the paper's controller).  On clean
        sensors it changes nothing.
    gate : float or None
        The inner filter's innovation gate [standard deviations] (see
        :class:`~dcee_abs.estimation.RegularizedParticleFilter`; None: off).
    horizon_fraction : float
        Each candidate torque is held for ``round(s / (horizon_fraction k*))``
        periods (at least 1, at most ``horizon_max``) before its force and peak are
        predicted, where ``s = max|tau| R dt / (I_w U)`` is the slip the largest
        torque step moves in one period and ``k*`` the believed peak slip (of the
        posterior mean's curve; :func:`~dcee_abs.road.tyre.magic_formula_peak_slip`)
        [-] (default 0.25; 0: one period always, the paper's, in
        :data:`PAPER_SETTINGS`).  The step moves the slip as ``1 / U``: at 2 m/s one
        period of +400 N m takes a wheel from free rolling to the peak of a sharp
        curve (C near 2, peak slip 0.02), which looks ideal one period ahead, and
        behind it the next, where the friction has collapsed and the wheel takes a
        tenth of a second at zero torque to spin up again (0.9.2: on the C = 2
        world curve the car did not stop, ``docs/dcee.md``).  On the paper's dry
        curve (peak slip 0.15) the horizon grows only below 1.6 m/s.
    horizon_max : int
        Most periods of that horizon (default 10) [-].
    brake_horizon : bool
        With a lagging brake DCEE is told of (``model_actuator``), each candidate is
        held at least ``ceil((dead + tau) / dt)`` periods, the brake's dead time and
        one time constant: the time a command takes to show in the wheel (12 periods
        for the hydraulic preset; none for the ideal brake) (default on; 0.9.6).  The
        periods this adds beyond ``horizon_fraction``'s are integrated as one interval
        with the model's sub-step rule (``ceil(interval / tau)``), not period by
        period (at 2000 particles the step's p99 was 1.5 ms period by period), and
        only above :data:`BRAKE_HORIZON_SPEED` (15 km/h).
        With one period a candidate's torque had barely moved when its force was
        predicted, so every candidate looked alike: with the hydraulic preset on dry
        DCEE stopped at 1.217 of the bound (mean of two seeds), with this horizon at
        1.062 (``docs/reliability.md``).  Off in :data:`PAPER_SETTINGS`.
    reached_torque : bool
        With the brake horizon (``brake_horizon``, above :data:`BRAKE_HORIZON_SPEED`),
        each candidate is judged by the torque the told brake reaches with it held for
        the brake's lag after its arrival
        (:meth:`~dcee_abs.vehicle.actuator.HydraulicBrake.preview`), held over the
        horizon, instead of the torque of the first period it arrives in
        (default on; 0.9.27).  The hydraulic preset's lag and rate limit let the
        first period's torque move by at most 30-60 N m whatever the command, so
        +400 and 0 N m were judged nearly alike, and near the peak on dry the
        command climbed on while the wheel ran past it.  Measured in
        ``docs/reliability.md`` (0.9.27).  No effect with the ideal brake nor below
        that speed; off in :data:`PAPER_SETTINGS`.
    ring_extrapolation : bool
        With toothed wheel-speed rings, give the filter each reading carried to
        now: the reading plus the slope of the ring's last two distinct readings
        times the reading's age (the middle of the tooth interval it averages;
        :meth:`~dcee_abs.control.signals.RingReadingVariance.extrapolated`), as
        an ECU extrapolates its wheel-speed channel (default on; 0.9.8; needs
        fault handling, whose monitor follows the rings).  The lock guard and the
        fault checks keep the readings as they come.  Without it the filter saw
        the wheel 2-3 rad/s behind during the first brake ramp on dry, the wheel
        overshot to slip 0.2 and the belief settled on a sharp curve that took
        0.6 s to correct (``docs/reliability.md``).  No effect with the paper's
        sensors.
    ring_windows : bool
        With toothed wheel-speed rings, weigh each particle by its own mean wheel
        speed over the tooth interval a reading averages
        (:class:`~dcee_abs.estimation.ring.RingHistory`), instead of the reading
        carried to now with an age-grown variance (``ring_extrapolation``, which
        it replaces for the filter).  Off by default (0.9.10): over six seeds of
        dry, wet, snow and dry->wet it stopped closer with the hydraulic brake
        and further with the ideal one (``docs/reliability.md``).  Needs fault
        handling; no effect with the paper's sensors.
    held_peak : float or None
        The peak of eq. (24)'s exploitation term becomes the part of it the wheel can
        hold with the slip it knows: ``F*_bar`` times
        :func:`~dcee_abs.road.tyre.held_peak_share` of the posterior mean's curve at
        the posterior's front-slip spread, low-passed with this time constant [s]
        (:data:`HELD_PEAK_TIME`, 0.05, is the value measured; 0.9.12).  On the
        paper's broad peaks the share stays within 0.3 % of one above 5 m/s; on a
        pointed one (C near 2, E near -15, peak slip 0.025) it is a few per cent lower, and DCEE holds the wheel left of
        the peak, away from the fall past it.  Without it, on such a curve DCEE held
        the peak torque itself, the wheel ran past the peak whenever the filter's slip
        lagged (the slip's measurement noise is 0.7 of the peak slip per sample at
        12 m/s), and every few tens of milliseconds the torque fell by 400-1600 N m
        and climbed back.  None (the default): the paper's ``F*_bar``.  Off by
        default because on 60 world surfaces it cut the worst run and the median
        but not the 95th percentile, and on the paper's roads it cost up to 1 % on
        snow (``docs/robustness.md``, 0.9.12).
    low_speed_ceiling : (float, float), bool or None
        ``(share, speed)``: below ``speed`` [m/s] (the filter's U; ``inf``: at every
        speed) DCEE's command is at most ``share`` [-] (up to 2) of the torque that
        holds the wheel at the believed peak, :meth:`peak_torque` (eq. 6 at a
        steady slip).  Below it (a share under 1) the wheel sits on the rising
        side of its curve, a stable slip; above it, past the
        peak, the wheel runs to lock faster the slower the car (its slip moves as
        ``1 / U``), faster than a loop that sees the wheel late can follow.  None
        or True (the default): :data:`DEFAULT_LOW_SPEED_CEILING`; False: none
        (:data:`PAPER_SETTINGS`).  Front brakes only (off with four: not
        measured).  Measured in ``docs/reliability.md`` (0.9.19): with toothed
        rings and the hydraulic brake on dry the wheel cycled to lock every
        0.15-0.2 s below 6 m/s, its tyre carrying 0.65-0.75 of the peak force;
        with the ceiling 0.97 in one seed, while in another the belief's D was
        2 % high, the ceiling at the true peak, and the wheel still cycled below
        4 m/s.  From 0.9.19 to 0.9.20 it was on by default only where the loop
        sees the wheel late (a told lagging brake, toothed rings); with the
        paper's brake and sensors it shortened the world's stops too (world60
        over the oracle, paired -0.0070, 104 of 120 runs better, and ice
        -0.0065) and left the paper's roads as they were over 36 seeds
        (``docs/robustness.md``, 0.9.20).
    collapse_ceiling : (float, float), bool or None
        ``(share, threshold)``: while the believed curve (the posterior mean's B, C,
        E) keeps less than ``threshold`` [-] of its peak friction at twice its peak
        slip (:func:`~dcee_abs.road.tyre.friction_behind_peak`), DCEE's command is
        at most ``share`` [-] (up to 2) of the torque that holds the believed peak
        (:meth:`peak_torque`), at every speed.  On such a curve (C near 2, peak
        slip near 0.025: a wheel past the peak runs on to lock) DCEE's steps of
        +400 N m, one period ahead no worse than any other, took the wheel to slip
        0.15-0.19 every 0.05-0.1 s, the tyre carrying 0.23-0.4 of its peak for
        20-30 ms.  The paper's curves keep 0.87 (dry) to 0.98 (snow) there, so
        their beliefs seldom pass under the threshold; a ceiling at every speed
        on every curve had cost snow 1.9 % and a change from ice to dry 2.8 times
        the oracle's distance, for there the belief's peak was below the road's
        (``docs/robustness.md``, 0.9.20).  None or True (the default):
        :data:`DEFAULT_COLLAPSE_CEILING`; False: none (:data:`PAPER_SETTINGS`).
        Front brakes only (off with four: not measured), and off while the fault
        handling holds a sensor failed or noisier than its data sheet (the
        belief's shape is then not to be trusted: under ten times the noise on
        every speed, snow seed 1, the ceiling held the torque low before the
        handler's fallback took the mean of it, 1.514 of the bound against
        1.159 without it).  Measured in ``docs/robustness.md`` (0.9.21).
    rear_friction_share : float
        With all four brakes (``ControlContext.brakes == "all"``): the rear
        axle's torque is this share of the front's, times the ratio of the axle
        loads the filter sees (the rear at the friction DCEE finds at the
        front: both axles are on the same road) [-].  DCEE's dual cost explores
        on the front axle, where the paper puts it; the rear follows, and is
        released (halved each period) while its slip runs ahead of the front's
        by half, or the measured rear slip (20 and 100 Hz low-passes on U and
        omega_r) passes :data:`REAR_RELEASE_SLIP`.  The filter's model is told
        the rear torque.  (Tracking the front slip on the rear with the
        baselines' slip law was tried first: worst 1.861 of the four-wheel
        bound, ``docs/four_wheel.md``.)  A car without a body-speed sensor is
        refused with all brakes (the braked rear wheels give no reference).
    """

    name: ClassVar[str] = "dcee"
    needs_truth: ClassVar[bool] = False
    diagnostic_fields: ClassVar[tuple[str, ...]] = (
        "tau", "F_bar", "F_star_bar", "P", "J", "D_est", "kappa_est", "n_eff", "resets",
        "held_share",
        *LockGuard.fields, *FaultHandler.fields)

    def __init__(self, particles: int = 2000, actions=DEFAULT_ACTIONS, M: int = DCEE_M,
                 sigma_f: float = DCEE_SIGMA_F, cost: str = "squared", retrogressive: bool = True,
                 trigger: str = "innovation", roughening=DEFAULT_ROUGHENING,
                 gap_reset: tuple[float, float] | None = DEFAULT_GAP_RESET,
                 relative_roughening=DEFAULT_RELATIVE_ROUGHENING, step_ratio: float = 2.0,
                 step_ratio_below: float = STEP_RATIO_BELOW,
                 prior: UniformPrior | MixturePrior | str | None = None,
                 wide_prior: UniformPrior | MixturePrior | bool | None = None,
                 low_friction_prior: UniformPrior | MixturePrior | bool | None = None,
                 model_actuator: bool = True,
                 guard: LockGuard | bool | None = True,
                 fault_handling: FaultHandler | bool = True, gate: float | None = 6.0,
                 rear_friction_share: float = 1.0, horizon_fraction: float = DEFAULT_HORIZON[0],
                 horizon_max: int = DEFAULT_HORIZON[1], brake_horizon: bool = True,
                 reached_torque: bool = True,
                 ring_extrapolation: bool = True, ring_windows: bool = False,
                 held_peak: float | None = None,
                 settled_roughening=DEFAULT_SETTLED_ROUGHENING,
                 settled_relative_roughening=DEFAULT_SETTLED_RELATIVE_ROUGHENING,
                 settle_time: float | None = DEFAULT_SETTLE_TIME,
                 keep_force_sign: bool = False, edge_widen: bool = True,
                 start_widen: tuple[int, float] | bool = True,
                 low_speed_ceiling: tuple[float, float] | bool | None = None,
                 collapse_ceiling: tuple[float, float] | bool | None = None) -> None:
        actions = np.asarray(actions, dtype=float)
        if actions.ndim != 1 or actions.size < 2 or not np.all(np.isfinite(actions)):
            raise ValueError(f"actions {actions!r} must be two or more finite increments")
        if int(M) != M or M < 2:
            raise ValueError(f"M={M!r} must be an integer >= 2")
        if not sigma_f > 0:
            raise ValueError(f"sigma_f={sigma_f!r} N must be > 0")
        if cost not in ("squared", "literal"):
            raise ValueError(f"cost {cost!r} must be 'squared' or 'literal'")
        check_particle_count(particles)
        self.particles = int(particles)
        self.actions = actions
        self.M = int(M)
        self.sigma_f = float(sigma_f)
        self.cost = cost
        self.retrogressive = bool(retrogressive)
        self.trigger = trigger
        self.roughening = roughening
        if gap_reset is not None and not (0 < gap_reset[0] < 1 and gap_reset[1] > 0):
            raise ValueError(f"gap_reset {gap_reset!r} must be (fraction in (0, 1), seconds > 0)")
        self.gap_reset = gap_reset
        check_substep_settings(step_ratio, step_ratio_below)   # an early error
        self.step_ratio = float(step_ratio)
        self.step_ratio_below = float(step_ratio_below)
        self.relative_roughening = relative_roughening
        if settle_time is not None and (isinstance(settle_time, bool) or not (
                settle_time >= 0 and math.isfinite(settle_time))):
            raise ValueError(f"settle_time {settle_time!r} s must be >= 0 and finite, or None")
        self.settle_time = None if settle_time is None else float(settle_time)
        self.settled = (None if settle_time is None
                        else (settled_roughening, settled_relative_roughening))
        prior = named_prior(prior)
        if prior is not None and not isinstance(prior, PRIORS):
            raise ValueError(f"prior {prior!r} must be a UniformPrior or MixturePrior")
        self.prior = prior
        if wide_prior is True:
            wide_prior = WORLD_PRIOR
        self._wide_default = wide_prior is None      # on with the front brakes only
        if wide_prior not in (None, False) and not isinstance(wide_prior, PRIORS):
            raise ValueError(f"wide_prior {wide_prior!r} must be a UniformPrior, a MixturePrior, "
                             "True, False or None")
        self.wide_prior = wide_prior or None
        self._low_default = low_friction_prior is None   # on with the front brakes only
        if low_friction_prior is True or low_friction_prior is None:
            low_friction_prior = LOW_FRICTION_PRIOR
        if low_friction_prior is not False and not isinstance(low_friction_prior, PRIORS):
            raise ValueError(f"low_friction_prior {low_friction_prior!r} must be a UniformPrior, "
                             "a MixturePrior, True, False or None")
        self.low_friction_prior = low_friction_prior or None
        self.model_actuator = bool(model_actuator)
        if guard is True:                 # (told of the brake as DCEE is)
            guard = LockGuard(model_actuator=self.model_actuator)
        if guard is not None and guard is not False and not isinstance(guard, LockGuard):
            raise ValueError(f"guard {guard!r} must be a LockGuard, True, False or None")
        self.guard = guard or None
        self.faults = fault_handler(fault_handling)
        if gate is not None and not gate > 0:
            raise ValueError(f"gate {gate!r} must be > 0 standard deviations or None")
        self.gate = gate
        if not 0 < rear_friction_share <= 1.5:
            raise ValueError(f"rear_friction_share {rear_friction_share!r} must be in (0, 1.5]")
        self.rear_friction_share = float(rear_friction_share)
        if not (horizon_fraction >= 0 and math.isfinite(horizon_fraction)):
            raise ValueError(f"horizon_fraction {horizon_fraction!r} must be >= 0 and finite")
        if int(horizon_max) != horizon_max or horizon_max < 1:
            raise ValueError(f"horizon_max {horizon_max!r} must be an integer >= 1")
        self.horizon_fraction = float(horizon_fraction)
        self.horizon_max = int(horizon_max)
        self.brake_horizon = bool(brake_horizon)
        self.reached_torque = bool(reached_torque)
        self.ring_extrapolation = bool(ring_extrapolation)
        self.ring_windows = bool(ring_windows)
        if held_peak is not None and (isinstance(held_peak, bool)
                                      or not (held_peak > 0 and math.isfinite(held_peak))):
            raise ValueError(f"held_peak {held_peak!r} must be a time constant > 0 s or None")
        self.held_peak = None if held_peak is None else float(held_peak)
        self.keep_force_sign = bool(keep_force_sign)
        self.edge_widen = bool(edge_widen)
        if start_widen is True:
            start_widen = DEFAULT_START_WIDEN
        self.start_widen = (None if start_widen is False or start_widen is None
                            else check_start_widen(start_widen))
        if low_speed_ceiling is True or low_speed_ceiling is None:
            low_speed_ceiling = DEFAULT_LOW_SPEED_CEILING
        if low_speed_ceiling is not False:
            low_speed_ceiling = _checked_ceiling(
                "low_speed_ceiling", low_speed_ceiling, "speed",
                "speed > 0 m/s (inf: at every speed)", lambda v: v > 0 and not math.isnan(v))
        self.low_speed_ceiling = low_speed_ceiling or None
        if collapse_ceiling is True or collapse_ceiling is None:
            collapse_ceiling = DEFAULT_COLLAPSE_CEILING
        self.collapse_ceiling = (None if collapse_ceiling is False
                                 else _checked_ceiling("collapse_ceiling", collapse_ceiling,
                                                       "threshold", "threshold in (0, 1]",
                                                       lambda v: 0 < v <= 1))
        self._largest_step = float(np.max(np.abs(actions)))
        self.filter: RegularizedParticleFilter | None = None
        self._resampler = StratifiedResampler()
        self._diag = dict.fromkeys(self.diagnostic_fields, 0.0)

    def describe(self) -> str:
        """The settings in one line."""
        return (f"{self.particles} particles, actions {tuple(float(a) for a in self.actions)} "
                f"N m, M={self.M}, sigma_f={self.sigma_f:g} N, cost={self.cost}, "
                f"roughening={self.roughening}, relative={self.relative_roughening}, "
                + ("" if self.settled is None else
                   f"settled after {self.settle_time:g} s roughening={self.settled[0]}, "
                   f"relative={self.settled[1]}, ")
                + f"retrogressive="
                f"{self.trigger if self.retrogressive else 'off'}, gap_reset={self.gap_reset}, "
                f"step_ratio={self.step_ratio:g} below {self.step_ratio_below:g} m/s, "
                + (f"horizon {self.horizon_fraction:g} of the peak slip (at most "
                   f"{self.horizon_max} periods)" if self.horizon_fraction else "one period")
                + (", at least the told brake's lag" if self.brake_horizon else "")
                + (", candidates judged by the torque the brake reaches"
                   if self.brake_horizon and self.reached_torque else "")
                + ("" if self.ring_extrapolation else ", ring readings as they come")
                + (", ring readings as each particle's interval means" if self.ring_windows
                   else "")
                + ("" if self.held_peak is None else
                   f", the peak held with the slip spread ({self.held_peak:g} s)")
                + (", only curves that brake to a locked wheel" if self.keep_force_sign else "")
                + (", the wide prior for a belief held at the low-friction prior's sharp "
                   "corner" if self.edge_widen else "")
                + ("" if self.start_widen is None else
                   f", the wide prior after {self.start_widen[0]} resets in the first "
                   f"{self.start_widen[1]:g} s")
                + ("" if self.low_speed_ceiling is None else
                   (", at every speed" if math.isinf(self.low_speed_ceiling[1]) else
                    f", below {self.low_speed_ceiling[1]:g} m/s")
                   + f" at most {self.low_speed_ceiling[0]:g} of the believed peak's torque "
                   "(front brakes only)")
                + ("" if self.collapse_ceiling is None else
                   f", while the believed curve keeps under {self.collapse_ceiling[1]:g} of "
                   "its peak at twice its peak slip at most "
                   f"{self.collapse_ceiling[0]:g} of the torque that holds it (front brakes "
                   "only)")
                + ("" if self.prior is None else f", prior {self.prior}")
                + (", when lost the world box with E <= 1 (front brakes only)"
                   if self._wide_default else
                   ", no wide prior" if self.wide_prior is None else
                   f", when lost {self.wide_prior}")
                + ("" if self.low_friction_prior is None else
                   ", at low friction the low-friction prior"
                   + (" (front brakes only)" if self._low_default else ""))
                + (", guard off" if self.guard is None else f", guard {self.guard.slip_release:g}")
                + (", fault handling off" if self.faults is None else "")
                + (", no gate" if self.gate is None else f", gate {self.gate:g} sigma"))

    @property
    def diagnostics(self):
        if self._diag is None:
            tau, F_bar, F_star_bar, P, J, post, n_eff, resets, share = self._last
            mean = post.mean
            self._diag = {"tau": tau, "F_bar": F_bar, "F_star_bar": F_star_bar, "P": P, "J": J,
                          "D_est": float(mean[COL["D"]]),
                          "kappa_est": float(slip(mean[COL["omega_f"]], mean[COL["U"]],
                                                  self._ctx.vehicle.R, U_FLOOR)),
                          "n_eff": n_eff, "resets": resets, "held_share": share,
                          **(self.guard.diagnostics if self.guard is not None
                             else dict.fromkeys(LockGuard.fields, 0.0)),
                          **(self.faults.diagnostics if self.faults is not None
                             else NO_FAULT_RECORD)}
        return self._diag

    @property
    def inner_estimator(self) -> RegularizedParticleFilter | None:
        """The RPF inside, for logging its posterior (read only)."""
        return self.filter

    def reset(self, context: ControlContext) -> None:
        self._ctx = context
        self._rng = context.rng
        self.filter = RegularizedParticleFilter(
            context.vehicle, self.particles, dt=context.dt,
            model=DoubleCornerModel(context.vehicle, dt=context.dt, step_ratio=self.step_ratio,
                                    step_ratio_below=self.step_ratio_below),
            trigger=self.trigger if self.retrogressive else None, prior=self.prior,
            wide_prior=(WORLD_PRIOR_E1 if context.brakes != "all" else None)
            if self._wide_default else self.wide_prior, gate=self.gate,
            low_friction_prior=None if self._low_default and context.brakes == "all"
            else self.low_friction_prior,
            regulariser=_regulariser(self.roughening, self.relative_roughening),
            settled_regulariser=None if self.settled is None else _regulariser(*self.settled),
            settle_time=0.0 if self.settle_time is None else self.settle_time,
            keep_force_sign=self.keep_force_sign, start_widen=self.start_widen,
            edge=EdgeMonitor(steps=max(round(EDGE_TIME / context.dt), 1)) if self.edge_widen
            else None,
            ring=RingHistory(context.dt) if (self.ring_windows and self.faults is not None
                                             and ring_teeth(context.wheel_sensor)) else None)
        if self._four_refused(context):
            raise InputError("DCEE with all brakes needs a body-speed sensor (no "
                             "reference-speed estimate from braked wheels yet)")
        if self.guard is not None:
            self.guard.reset(context)
        if self.faults is not None:
            self.faults.reset(context)
        self._brake = None
        if self.model_actuator:
            self._brake = parse_actuator(context.actuator)
            self._brake.reset(context.dt, context.u_max)
            dead = getattr(self._brake, "dead", 0.0)
            self._arrival = int(np.ceil(dead / context.dt - 1e-9)) + 1   # periods to arrive
            # (the periods a command takes to show in the wheel: dead time and one lag)
            lag = dead + getattr(self._brake, "tau", 0.0)
            self._brake_periods = (int(np.ceil(lag / context.dt - 1e-9)) if self.brake_horizon
                                   else 0)
        else:
            self._brake_periods = 0
        self._ceiling = None if context.brakes == "all" else self.low_speed_ceiling
        self._collapse = None if context.brakes == "all" else self.collapse_ceiling
        self._applied = 0.0                  # the torque the wheel got, as far as it knows
        self._u = 0.0
        self._four = context.brakes == "all"
        self._brake_rear = copy.deepcopy(self._brake) if self._four else None
        self._applied_rear = self._u_rear = 0.0
        self._rear_lp = (LowPassFilter(20.0, context.dt), LowPassFilter(100.0, context.dt))
        self._P: float | None = None
        self._slip_spread: float | None = None    # (low-passed, for the held peak)
        self._gap_time = 0.0
        self._last_reset_t = 0.0
        self._gap_armed = True
        self._lost_for = 0.0

    def step(self, measurement: Measurement) -> float:
        f = self.filter
        brake = self._brake
        if self.faults is not None:
            measurement = self.faults.check(measurement)
            if self.faults.monitor.noise_changed:
                f.widen_noise(self.faults.monitor.noise_scale)   # noisier than the data sheet
        if brake is not None and measurement.k > 0:
            self._applied = brake.apply(measurement.u_prev)   # what the wheel got since
            if self._brake_rear is not None:
                self._applied_rear = self._brake_rear.apply(measurement.u_prev_rear)
        elif self._four:
            self._applied_rear = measurement.u_prev_rear
        if measurement.k == 0 or (self.faults is not None and self.faults.monitor.recalibrated):
            post = f.reset(measurement.y, self._rng)     # (a bias found: start again)
        else:
            applied = self._applied if brake is not None else measurement.u_prev
            m = self.faults.monitor if self.faults is not None else None
            y = measurement.y
            windowed = m is not None and m.windows is not None and f.ring is not None
            if windowed:
                scale, windows = m.window_scale, m.windows
            else:
                scale, windows = (None if m is None else m.variance_scale), None
                if m is not None and m.reading_shift is not None and self.ring_extrapolation:
                    y = np.asarray(y, dtype=float) + np.asarray(m.reading_shift)  # (NaN stays NaN)
            post = f.step(y, applied, P=self._P, variance_scale=scale,
                          u_rear=self._applied_rear, windows=windows)
        u_prev = measurement.u_prev
        ps = f.particles
        idx = self._resampler.resample(post.weights, self._rng, self.M)
        sub = ps.values[idx]
        base = u_prev if brake is None else brake.torque     # (what the brake has reached)
        u = np.minimum(np.maximum(base + self.actions, 0.0), self._ctx.u_max)   # eq. (23b-c)
        if self._four:
            self._y = measurement.y
            self._u_rear = self._rear_torque(post)
            rear = (self._u_rear if brake is None or isinstance(brake, IdealBrake)
                    else self._brake_rear.preview(self._u_rear, self._arrival))
        else:
            rear = 0.0
        collapse = self._collapse is not None and not self._sensors_doubted()
        # the believed peak slip, found once for the horizon and the collapse ceiling
        peak = self._believed_peak_slip(post) if collapse else None
        fine = self._slip_horizon(post, peak)   # (the told brake's lag beyond it: one interval)
        lag = self._lag_periods(post)
        F_bar, F_star_bar, P = self.evaluate(
            sub, u if brake is None else self._arriving(u, lag if self.reached_torque else 0),
            rear, fine, max(lag - fine, 0))
        share = self._held_share(post)
        gap = F_bar - share * F_star_bar
        J = gap * gap + P if self.cost == "squared" else np.abs(gap) + P
        a = int(np.argmin(J))
        self._P = float(P[a])
        self._u = float(u[a])
        if self._ceiling is not None and post.mean[COL["U"]] < self._ceiling[1]:
            self._u = min(self._u, self._ceiling[0] * self.peak_torque(float(F_star_bar[a])))
        if collapse and self._believed_collapsing(post, peak):
            self._u = min(self._u, self._collapse[0] * self.peak_torque(float(F_star_bar[a])))
        if self.guard is not None:
            lessons = self.guard.diagnostics.get("guard_lessons", 0.0)
            gripped = self.guard.diagnostics.get("guard_gripped", 0.0)
            # (front brakes only: with four, the filter declares itself lost on dry in
            # every seed while DCEE brakes well, docs/four_wheel.md)
            lost = f.diagnostics["lost"] and not self._four
            self._lost_for = self._lost_for + self._ctx.dt if lost else 0.0
            self._u = self.guard.apply(measurement, self._u,
                                       lost=self._lost_for >= LOST_FALLBACK_TIME,
                                       noise=self._slip_noise())
            if self.guard.diagnostics["guard_lessons"] > lessons:
                f.request_widen()           # the wheel showed a peak the prior did not hold
            if self.guard.diagnostics["guard_gripped"] > gripped and self.retrogressive:
                f.request_reset()           # the road grips better than the guard learnt
        out = (self._u, self._u_rear) if self._four else self._u
        if self.faults is not None:
            out = self.faults.command(out)
            self._u, self._u_rear = (out, 0.0) if not self._four else out
        self._watch_gap(measurement.t, float(F_bar[a]), float(F_star_bar[a]), sub)
        # The diagnostics record is assembled when read, outside the control step.
        self._last = (float(u[a] - base), float(F_bar[a]), float(F_star_bar[a]), self._P,
                      float(J[a]), post, f.diagnostics["n_eff"], f.diagnostics["resets"], share)
        self._diag = None
        return out

    @staticmethod
    def _four_refused(context) -> bool:
        return context.brakes == "all" and not context.body_speed

    def _rear_torque(self, post) -> float:
        """The rear axle's torque [N m]: the front's, times ``rear_friction_share`` and the
        ratio of the axle loads (the rear at the front's friction), released while the
        rear wheel the filter sees slips past the front (see ``rear_friction_share``)."""
        mean = post.mean
        f = self.filter.model.forces(*(mean[[i]] for i in range(7)))
        kappa_f, kappa_r = float(f.kappa_f[0]), float(f.kappa_r[0])
        Fz_f, Fz_r = float(f.Fz_f[0]), float(f.Fz_r[0])
        base = self._applied if self._brake is not None else self._u
        u = self.rear_friction_share * base * (Fz_r / Fz_f if Fz_f > 0 else 0.0)
        y = self._y
        lpU, lpw = self._rear_lp
        U = lpU.filter(float(y[0])) if math.isfinite(y[0]) else lpU.value
        w = lpw.filter(float(y[2])) if math.isfinite(y[2]) else lpw.value
        measured = (w * self._ctx.vehicle.R / U - 1.0
                    if U is not None and w is not None and U > 1.0 else 0.0)
        if (kappa_r < min(kappa_f, -0.02) * 1.5        # the rear slips ahead: let it go
                or measured < -REAR_RELEASE_SLIP):
            u = 0.5 * self._u_rear
        return min(max(u, 0.0), self._ctx.u_max) if math.isfinite(u) else self._u_rear

    def peak_torque(self, F_star: float) -> float:
        """The brake torque that holds a front wheel at a steady slip while its tyre
        carries ``F_star`` (the front-only car; used by ``low_speed_ceiling``).

        Eq. (6) with the wheel turning down with the car: ``I_w domega/dt = -u + R F``
        and ``domega/dt = -a / R`` (the slip's own change neglected), so
        ``u = R F + I_w a / R``, with the deceleration ``a = 2 F / m`` of the two front
        tyres alone (the rear rolls free): the shared slip law
        (:func:`~dcee_abs.control.slip_law.slip_tracking_torque`) at a slip that does
        not change, its transport factor ``1 + kappa`` taken at 1.

        Parameters
        ----------
        F_star : float
            Braking force of one front tyre [N] (DCEE's believed peak ``F*_bar``).

        Returns
        -------
        float
            Brake torque per front wheel [N m], 0 for a force that does not brake.
        """
        v = self._ctx.vehicle
        return max(slip_tracking_torque(0.0, 0.0, U_FLOOR, -2.0 * F_star / v.m, -F_star, v), 0.0)

    def _slip_noise(self) -> float:
        """The measured slip's standard deviation over the data sheet's [-]: the root of
        the larger of U's and omega_f's noise scales the fault handling holds (1 without
        it), so that a noise burst widens the guard's slip noise bound too."""
        m = None if self.faults is None else self.faults.monitor
        return 1.0 if m is None else math.sqrt(max(m.noise_scale[0], m.noise_scale[1]))

    def _sensors_doubted(self) -> bool:
        """Whether the fault handling holds a sensor failed, or noisier than its data
        sheet: then the believed curve's shape is not to be trusted."""
        m = None if self.faults is None else self.faults.monitor
        return m is not None and (any(s not in ("ok", "absent") for s in m.status)
                                  or max(m.noise_scale) > 1.0)

    @staticmethod
    def _believed_peak_slip(post) -> float:
        """The peak slip of the posterior mean's curve [-] (:func:`magic_formula_peak_slip`)."""
        mean = post.mean
        return magic_formula_peak_slip(mean[COL["B"]], mean[COL["C"]], mean[COL["E"]])

    def _believed_collapsing(self, post, peak: float | None = None) -> bool:
        """Whether the posterior mean's curve keeps less than ``collapse_ceiling``'s
        threshold of its peak friction at :data:`COLLAPSE_SLIP_FACTOR` times its peak
        slip ``peak`` [-] (None: found here)."""
        mean = post.mean
        behind = friction_behind_peak(mean[COL["B"]], mean[COL["C"]], mean[COL["E"]],
                                      COLLAPSE_SLIP_FACTOR, peak)
        return behind < self._collapse[1]

    def _arriving(self, commands: np.ndarray, later: int = 0) -> np.ndarray:
        """The torque [N m] each command gives the wheel ``later`` periods after the first
        period it reaches it (after the brake's dead time), from the brake's present
        state (``reached_torque``: the brake horizon's lag)."""
        if isinstance(self._brake, IdealBrake):
            return commands                  # (the torque is the command: no copy per candidate)
        return self._brake.preview(commands, self._arrival + later)

    def _watch_gap(self, t: float, F_bar: float, F_star_bar: float, sub: np.ndarray) -> None:
        if self.gap_reset is None or not self.retrogressive:
            return
        if self.filter.diagnostics["reset"]:
            self._last_reset_t = t
            self._gap_time = 0.0
        g, T = self.gap_reset
        if F_star_bar > 0 and (F_star_bar - F_bar) > g * F_star_bar:
            # (not counted while the belief has the wheel behind a collapsed peak,
            # where a gap is the wheel spinning up, not a wrong belief)
            if not self._believed_collapsed(sub):
                self._gap_time += self._ctx.dt
        else:
            self._gap_time = 0.0
            self._gap_armed = True          # the gap closed: the next one may fire
        if self._gap_armed and self._gap_time >= T and t >= 0.1 and t - self._last_reset_t >= 0.1:
            self.filter.request_reset()
            self._gap_time = 0.0
            self._last_reset_t = t
            self._gap_armed = False

    def _held_share(self, post) -> float:
        """The share of the believed peak DCEE aims at (``held_peak``): the posterior
        mean's :func:`~dcee_abs.road.tyre.held_peak_share` at the front-slip spread
        low-passed over ``held_peak`` seconds (1 without it)."""
        if self.held_peak is None:
            return 1.0
        spread = post.front_slip_std(self._ctx.vehicle.R)
        if self._slip_spread is None:
            self._slip_spread = spread
        else:
            self._slip_spread += min(self._ctx.dt / self.held_peak, 1.0) * (spread - self._slip_spread)
        mean = post.mean
        return held_peak_share(mean[COL["B"]], mean[COL["C"]], mean[COL["E"]],
                               self._slip_spread)

    def _horizon(self, post) -> int:
        """Periods each candidate torque is held for in the prediction
        (``horizon_fraction``, from the posterior mean; at least the told brake's lag,
        ``brake_horizon``, above :data:`BRAKE_HORIZON_SPEED`)."""
        return max(self._slip_horizon(post), self._lag_periods(post))

    def _lag_periods(self, post) -> int:
        """The told brake's lag in periods, above :data:`BRAKE_HORIZON_SPEED` (else 0)."""
        return self._brake_periods if post.mean[COL["U"]] > BRAKE_HORIZON_SPEED else 0

    def _slip_horizon(self, post, peak: float | None = None) -> int:
        """The periods of ``horizon_fraction`` alone (each predicted period by period),
        from the believed peak slip ``peak`` [-] if found already (None: found here, only
        as far as it matters)."""
        if self.horizon_fraction == 0.0:
            return 1
        mean = post.mean
        v = self._ctx.vehicle
        # the slip the largest torque step moves in one period, I_w dkappa/dt = R dT / U
        step = self._largest_step * v.R * self._ctx.dt / (v.I_w * max(mean[COL["U"]], U_FLOOR))
        if peak is None:
            # (a peak beyond step / (0.75 fraction) gives one period: no need to find it)
            peak = magic_formula_peak_slip(mean[COL["B"]], mean[COL["C"]], mean[COL["E"]],
                                           limit=step / (0.75 * self.horizon_fraction))
        return int(min(max(round(step / (self.horizon_fraction * peak)), 1), self.horizon_max))

    def _believed_collapsed(self, sub: np.ndarray) -> bool:
        """Whether most drawn particles have the wheel behind the peak of their curve,
        where its friction has collapsed below half its peak ``D``."""
        f = self.filter.model.forces(*(sub[:, i] for i in range(7)))
        collapsed = (f.dFx_f < 0.0) & (np.abs(f.Fx_f) < 0.5 * sub[:, COL["D"]] * f.Fz_f)
        return bool(np.mean(collapsed) >= 0.5)

    def evaluate(self, sub: np.ndarray, u: np.ndarray, u_rear: float = 0.0, periods: int = 1,
                 extra: int = 0):
        """``F_bar``, ``F*_bar`` [N] and ``P`` [N^2] of each candidate torque.

        Parameters
        ----------
        sub : ndarray (M, 7)
            The particles drawn for prediction.
        u : ndarray (A,)
            Candidate torques per front wheel [N m].
        u_rear : float
            The rear wheels' torque over the period [N m] (0: front-only braking).
        periods : int
            Periods each torque is held for before the force is predicted (1: the
            paper's one period, eq. 23).
        extra : int
            Further periods held, integrated as one interval (the told brake's lag
            beyond ``periods``; :meth:`DoubleCornerModel.predicted_force_and_peak`).

        Returns
        -------
        tuple of three ndarray (A,)
        """
        F, F_star = self.filter.model.predicted_force_and_peak(sub, u, u_rear, periods, extra)
        out = np.empty((3, F.shape[0]))
        kernels.dual_terms(F, F_star, self.sigma_f, out)
        return out[0], out[1], out[2]
