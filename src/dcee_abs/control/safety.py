"""A safety layer a controller cannot argue with: release before lock, never stop braking.

An ABS must first never hold a wheel locked and never leave the car without
brakes (SPEC 11); only then is it fast.  :class:`LockGuard` sits between a
controller and the brake and sees only the measurements, not the controller's
beliefs, so a wrong estimate cannot talk it out of acting:

* **Release.** From the measured speeds (the baselines' filters:
  :class:`~dcee_abs.control.signals.SpeedConditioner`) it forms the front slip;
  when it passes ``-slip_release`` above ``lock_speed`` (15 km/h) the wheel is going to
  lock on whatever surface this is, and the torque is cut by ``release_factor``
  every period until the slip is back within ``slip_recover``.  Between 7 and
  15 km/h only a wheel past ``slip_locked`` is released.  Told of a lagging brake,
  the guard ends the release on the slip it predicts ``release_lead`` times the
  brake's dead time and lag ahead (the slip plus its measured rate of recovery
  times that), for the brake goes on falling for that long after the command
  rises (0.9.20: before, a brake falling at its rate limit went on to 90-470 N m
  while the slip came back, and rebuilding took 70-90 ms: ``docs/reliability.md``).
  And once the slip, coming back at its measured rate, would be within
  ``slip_recover`` ``hold_lead`` leads ahead, the brake is held where it has reached
  instead of cut further: the wheel spins up already, and every period more of the
  cut is torque the brake must climb back at its rate (0.9.27: on DCEE's first
  overshoot on dry, toothed rings, a 75 ms release took the brake from 2655 to
  259 N m, and the brake took 75 ms to climb back to 2000 N m).
  SPEC 11's world has curves whose peak lies past a slip of 0.3 (out to 0.5): there a
  controller holding the peak is released again and again on the stable side.  So
  two releases in a row that showed no peak (neither lesson below, and the friction
  the wheel showed never rising) raise the slip that starts the next by
  ``release_raise`` (1.5), up to ``release_slip_max`` (0.5), until a lesson shows a
  peak the first start would catch or the road grips better (0.9.22: on a curve
  peaking at 0.34 the guard had released the wheel 127 times in one stop:
  ``docs/robustness.md``).  One such release is no evidence: DCEE's first overshoot
  on dry gives one, and a raise after it had started the release at the change to
  wet later (toothed rings, hydraulic brake: 1.118 -> 1.128 of the bound).
* **Re-apply in steps.**  After a release the torque has a ceiling that doubles
  every ``reapply_doubling`` while the torque presses against it (within 0.9
  of it), as production ABS builds pressure again in steps rather than at
  once; it lasts until the next release or until the road grips better
  (below).  Below ``lock_speed`` it stops growing once a release on this road
  has been slow (``learn_time`` or more: little friction behind the peak, as on
  ice), for there the slip noise hides a peak at a slip of 0.02 and a wheel
  driven over it again takes a second to spin up; where every release was
  quick it grows on (0.9.0: on snow a release at 15.0 km/h, over in 12 ms,
  had held the torque at its ceiling to the stop, for 1 % of distance).  That
  slow release is forgotten ``peak_memory`` after it ended, as what a lesson
  teaches is (0.9.2: before, a slow release that was no lesson was never
  forgotten, and on the sharp icy curve from 10 m/s it held the torque at the
  floor, half what the tyre carried, for most of the last 16 s of the stop:
  ``docs/robustness.md``).  It starts at
  ``hold_factor`` times the torque at which the release began, or, if less, at
  ``reapply_margin`` times the torque the tyre showed it can carry while the
  wheel spun up (the largest ``mu`` of the release after its lowest, below).  A
  release begun at no torque (at most the floor: the controller had cut it before
  the slip showed) starts at the torque the tyre showed (0.9.11: before, at the
  floor, and from ice to dry after 15 m the ceiling took half a second to reach
  dry's torque).
  On a curve whose friction collapses behind a peak at a
  small slip (ice, C near 2) a controller that jumps back to its old torque
  drives the wheel straight back to where it holds 0.01 of friction and takes
  a second to spin up again.
* **The peak, as the wheel shows it.** While the torque is released the
  wheel spins up, and the friction it shows (from its own acceleration, the
  baselines' estimate ``mu``) rises as the slip comes back over the peak of
  the curve, then falls on its stable side.  So the release also ends once
  ``mu`` has risen by ``peak_rise`` and fallen back below ``recover_fraction``
  of its largest value: on a curve whose peak lies at a slip of 0.02 (C near
  2, friction collapsing behind it) ending a release at a fixed slip of 0.15
  (as this guard first did) left the wheel behind the peak for good.  The
  slip where ``mu`` was largest is remembered (the least of the lessons within
  ``peak_memory``): a release begins already at twice it (never later than
  ``slip_release``), the floor acts only below it (and below ``slip_recover``),
  and the fallback holds at most 0.8 times it.  (Before 0.9.11 the start was
  also held to twice ``slip_recover``, so that any lesson started the next
  release at a slip of 0.1 or less: on the flat ice curve
  ``7.07074,1.36026,0.0682975,-5.40761``, peak at 0.145, the guard released in
  the stable range every 0.15 s, at 1.097 of the oracle's distance in
  ``docs/results/robustness_world60_0.9.10.md``.)  A release that lasted
  ``learn_time`` or more with ``mu`` rising to its end teaches the same: the
  wheel spun up slowly (a friction below about 0.16 behind the peak), and the
  peak lies at or below the slip where it ended.  What was learnt is forgotten
  ``peak_memory`` after the release that taught it, or at once when the wheel
  shows a friction well above the peak it learnt (``2 mu + 0.1``: the road
  got better, and a peak learnt on ice would make the guard release in dry's
  working range).  That last is counted (``guard_gripped``): a sign, from the
  wheel alone, that the road changed for the better, which DCEE passes to its
  filter as a reset (0.9.9).  The re-apply ceiling of the last release goes only
  then, not with a peak forgotten by age (before 0.9.11 it went with it, and on
  ice DCEE, asking +400 N m a period, reached 3000 N m within 7 ms of a
  forgotten peak).  The peak friction a lesson learns is the larger of the most
  ``mu`` of the release and the most the wheel showed braked within
  ``peak_memory`` before it, each braked reading the least over
  :data:`BRAKED_WINDOW` (60 ms), for the estimate lags a torque step or the
  brake's ramp and reads high meanwhile (0.5 on ice at DCEE's first step; 0.2
  there behind the hydraulic brake's ramp).  A slow spin-up on a curve that
  collapses behind its peak reads far less than the peak (0.9.28: before, the
  guard took 0.08-0.19 for the peak of a 0.63 road, its "grips better" fired on
  nearly every re-apply, DCEE reset its filter each time, and with the hydraulic
  brake two such curves did not stop: ``docs/robustness.md``).
* **Floor.** Outside a release, and while the slip is within ``slip_recover``
  (or within the slip of the peak the wheel has shown, if that is less),
  the torque is at least ``floor_friction`` times the front tyre's static load
  times the radius: braking at a friction below the lowest peak of any road
  (SPEC 11: 0.05).  (Past the peak of a curve whose friction collapses, C near 2,
  even that would hold the wheel back.)
* **Fallback.** When the controller has asked for less than the floor for
  ``stall_time`` while the car still moves, its estimate is taken as lost and
  the guard brakes on its own: the slip law of the baselines holding 0.8 of
  ``slip_recover`` (0.04), or of the peak's slip the wheel has shown if less,
  until the controller asks for more again.  On dry, whose peak is at 0.15, the
  tyre then carries a third of its peak: a DCEE whose filter is lost all the stop
  takes 3.5 times the bound.  Opt-in since 0.9.26, ``fallback_seek`` makes that
  slip seek the peak (:class:`SlipSeeker`: from 0.06, or 0.8 of the peak's slip
  shown, it steps the slip every 0.1 s and turns back when the friction the wheel
  shows fell over the last step): 1.14 there, but on the world campaign it cost
  two curves with C near 2 a tenth of the oracle's distance (``docs/reliability.md``
  and ``docs/robustness.md``, 0.9.26).  A controller may also declare its estimate
  lost (``apply(..., lost=True)``; DCEE does once its filter has been lost for
  0.2 s): the guard then brakes on that slip law whatever the controller asks,
  until the estimate is found again (0.9.4: DCEE not told of a hydraulic brake,
  its filter lost on dry, asked 0 with bursts above the floor every 50-70 ms,
  each of which ended the stall count, and the car did not stop:
  ``docs/reliability.md``).

**The brake.**  Told of a lagging brake (``ControlContext.actuator``, the hydraulic
preset of SPEC 12), the guard follows it as DCEE does: the friction the wheel shows
is that of the torque the wheel got, and a release's ceiling starts from the
torque the brake had reached, not from the command, which a release drops within
a few periods while the brake takes tens of milliseconds to follow (before 0.9.1
the friction was read with the command, so a release under-read it and its
ceiling started far below the tyre's torque: ``docs/reliability.md``).

Its record (``guard_release``, ``guard_fallback``, ``guard_releases``,
``guard_lessons``, ``guard_gripped``) joins the controller's diagnostics.  A
*lesson* is a release that showed where the peak is (either rule above), which
a release cut short by the slip coming back within ``slip_recover`` in a few
tens of milliseconds does not: DCEE with a ``wide_prior`` takes a lesson as evidence that its tyre
lies outside the first prior and widens it.
"""

from __future__ import annotations

import copy
import math
from collections import deque
from dataclasses import dataclass, field

from ..vehicle.actuator import parse_actuator
from .base import ControlContext, Measurement
from .signals import SpeedConditioner
from .slip_law import slip_rate, slip_tracking_torque


@dataclass
class SlipSeeker:
    """A slip that seeks the tyre's peak: perturb and observe on the friction the
    wheel shows (the guard's fallback).

    Every ``interval`` the slip is multiplied by ``gain`` (or divided by it, going
    down), within ``limits``; when the mean friction over the second half of the
    last interval is below that of the one before, it turns back. On a flat top it
    wanders by a step or two, on a sharp one it turns within a step.

    Parameters
    ----------
    interval : float
        Time between steps [s]: the slip law settles and the friction estimate's
        10 Hz filter follows within its first half.
    gain : float
        Factor of one step [-] (> 1).
    limits : tuple of float
        Smallest and largest slip magnitude [-].
    """

    interval: float = 0.1
    gain: float = 1.25
    limits: tuple[float, float] = (0.02, 0.25)

    def __post_init__(self):
        lo, hi = self.limits
        if not (self.interval > 0 and math.isfinite(self.interval) and self.gain > 1
                and math.isfinite(self.gain) and 0 < lo < hi < 1):
            raise ValueError(f"SlipSeeker needs interval > 0, gain > 1 and 0 < limits[0] < "
                             f"limits[1] < 1, got {self.interval!r}, {self.gain!r}, "
                             f"{self.limits!r}")

    def restart(self, t: float, slip: float) -> None:
        """Start seeking at time ``t`` [s] from the slip magnitude ``slip`` [-], upwards."""
        lo, hi = self.limits
        self.slip = min(max(slip, lo), hi)
        self._up, self._t, self._sum, self._n, self._last = True, t, 0.0, 0, -math.inf

    def update(self, t: float, mu: float) -> float:
        """The slip magnitude to hold at time ``t`` [s] [-], given the friction the
        wheel shows now, ``mu`` [-]."""
        if t - self._t >= 0.5 * self.interval:
            self._sum += mu
            self._n += 1
        if t - self._t >= self.interval:
            mean = self._sum / max(self._n, 1)
            if mean < self._last:
                self._up = not self._up
            self._last = mean
            lo, hi = self.limits
            step = self.gain if self._up else 1.0 / self.gain
            self.slip = min(max(self.slip * step, lo), hi)
            self._t, self._sum, self._n = t, 0.0, 0
        return self.slip


#: How long the friction the wheel shows braked must hold to count as what the road
#: carries [s]: the least over this window.  The estimate lags the torque (the 20 Hz
#: filter on the wheel's acceleration): after DCEE's first step on ice it read 0.5 for
#: 10 ms where the road carries 0.1, and through the hydraulic brake's 45 ms ramp on
#: ice 0.2 (0.9.28, by hand; 30 ms kept the ramp's reading, and the better road after
#: it was seen 0.16 s later).
BRAKED_WINDOW = 0.06


@dataclass
class LockGuard:
    """Release on incipient lock, keep braking when the controller stalls (module doc).

    Parameters
    ----------
    slip_release : float
        Front slip magnitude that starts a release [-] (until raised:
        ``release_raise``).
    release_raise : float or None
        When two releases in a row above ``lock_speed``, within ``peak_memory`` of
        each other, showed no peak (no lesson, the friction the wheel showed never
        rising) while no lesson is held, the slip that starts the next release is
        raised by this factor [-], up to ``release_slip_max``: the wheel was on the
        stable side of a curve whose peak lies beyond ``slip_release`` (SPEC 11's
        world has peaks out to a slip of 0.5).  A lesson whose slip the unraised
        start catches (twice it below ``slip_release``), or a road that grips
        better, takes it back.  None: never raised (before 0.9.22).
    release_slip_max : float
        The most a raise takes the start of a release to [-] (default 0.5,
        SPEC 11's lock and the world's largest peak slip; below ``slip_release`` it
        raises nothing).
    slip_recover : float
        Slip magnitude below which the release ends [-].
    release_factor : float
        Torque multiplier per period while releasing [-].
    hold_factor : float
        After a release the torque's ceiling starts at ``hold_factor`` times the
        torque at which the release began, or lower (``reapply_margin``) [-].
    reapply_doubling : float
        Time in which that ceiling doubles while the torque presses against it [s].
    reapply_margin : float or None
        The ceiling starts at most at this multiple of the torque the tyre
        showed during the release (the largest ``mu``, at its quasi-static load,
        times the radius) [-]; None: not used.
    floor_friction : float
        Friction of the floor torque [-].
    stall_time : float
        Time below the floor after which the controller counts as stalled [s].
    fallback_slip : float
        The largest slip the fallback holds, or starts from when it seeks [-]
        (negative).
    fallback_seek : SlipSeeker or None
        How the fallback's slip seeks the peak (opt-in); None (default): it holds
        0.8 of ``slip_recover`` or of the peak's slip shown if less.
    peak_rise, recover_fraction : float
        A release also ends when the friction shown by the wheel has risen by
        the fraction ``peak_rise`` (and by 0.03 at least, three times the noise
        of that estimate) from its lowest in the release and then fallen below
        ``recover_fraction`` of its largest value in the release [-].
    peak_memory : float
        How long the peak the wheel showed is remembered after the release
        that showed it [s], and a slow release (``learn_time``) after it ended:
        the road may change (a peak learnt on ice would make the guard release
        in dry's working range).  Also how far back before a lesson the friction
        the wheel showed braked counts towards the peak friction it learns.
    learn_time : float
        A release this long [s] whose ``mu`` rose to its end teaches that the
        peak is at or below the slip where it ended; one this long at all
        stops the ceiling growing below ``lock_speed`` until it is forgotten.
    lock_speed : float
        Body speed below which a release begins only past ``slip_locked`` [m/s]
        (default 15 km/h, the speed of SPEC 11's lock rule: below it a lock is
        allowed, and a controller may well brake at a large slip there).
    crawl_speed, slip_locked : float
        Body speed below which releases stop [m/s], and the slip past which a
        wheel counts as locked between it and ``lock_speed`` [-].  On ice whose
        locked friction is 0.01 a wheel left locked at 15 km/h takes two minutes
        to stop the car.  Production ABS steps aside at about 7 km/h, where a
        real tyre still slides at most of its peak; a Magic Formula curve with C
        near 2 keeps ``D sin(C pi / 2)``, almost nothing, at lock.  So the
        default is ``min_speed``'s 1 m/s (7 km/h before 0.9.29: on
        ``29.1166,1.99239,0.0576118,-1.77586`` the locked wheel took 27.6 s and
        33.6 m from 7 km/h to 1 m/s, the oracle 3.2 s and 4.7 m;
        ``docs/robustness.md`` 0.9.29).
    slip_noise_speed : float
        A release begins only at a slip above this over the body speed [m/s]:
        five standard deviations of the measured slip, which is 0.16 m/s over
        ``U`` with the paper's sensors (measured through
        :class:`~dcee_abs.control.signals.SpeedConditioner`), so that the
        noise of a slow wheel is not taken for a lock (times ``noise`` in
        :meth:`apply`, when the fault handling holds a sensor noisier).
    min_speed : float
        Body speed below which the floor and the fallback step aside too [m/s]; a
        controller lost or stalled below it gets the full brake (``u_max``).
    release_lead : float
        Told of a lagging brake, a release ends when the slip predicted this many
        times the brake's dead time plus lag ahead is within ``slip_recover`` [-]
        (0: on the slip now; with the ideal brake the lead is nothing).
    hold_lead : float
        Told of a lagging brake, a release holds the brake at the torque it has
        reached (it stops cutting) while the slip predicted this many leads ahead
        (each ``release_lead`` times the dead time plus lag) at its present rate of
        recovery is within ``slip_recover`` [-] (0: never held, the release cuts
        to its end, as before 0.9.27; nothing with the ideal brake).
    model_actuator : bool
        Whether the guard follows the brake it is told of
        (``ControlContext.actuator``; default on, as an ECU knows its brake):
        the friction the wheel shows and the torque a release began at are then
        those of the torque the brake reached, not of the command.  Off, it takes
        the command for the torque (exact with the paper's ideal brake).
    """

    slip_release: float = 0.3
    release_raise: float | None = 1.5
    release_slip_max: float = 0.5
    slip_recover: float = 0.05
    release_factor: float = 0.5
    hold_factor: float = 0.9
    reapply_doubling: float = 0.1
    reapply_margin: float | None = 1.25
    floor_friction: float = 0.03
    stall_time: float = 0.2
    fallback_slip: float = -0.06
    fallback_seek: SlipSeeker | None = None
    peak_rise: float = 0.1
    peak_memory: float = 1.0
    recover_fraction: float = 0.8
    learn_time: float = 0.1
    lock_speed: float = 15.0 / 3.6
    crawl_speed: float = 1.0
    slip_locked: float = 0.5
    slip_noise_speed: float = 0.8
    min_speed: float = 1.0
    release_lead: float = 1.0
    hold_lead: float = 4.0
    model_actuator: bool = True
    diagnostics: dict = field(default_factory=dict, init=False)

    fields = ("guard_release", "guard_fallback", "guard_releases", "guard_lessons",
              "guard_gripped")

    def __post_init__(self):
        if not 0 < self.slip_recover < self.slip_release < 1:
            raise ValueError(f"slip_recover {self.slip_recover!r} and slip_release "
                             f"{self.slip_release!r} must satisfy 0 < recover < release < 1")
        if not (0 < self.release_factor < 1 and 0 < self.hold_factor <= 1):
            raise ValueError("release_factor must be in (0, 1) and hold_factor in (0, 1]")
        if not (self.floor_friction >= 0 and self.stall_time > 0 and self.reapply_doubling > 0):
            raise ValueError("floor_friction >= 0, stall_time > 0 and reapply_doubling > 0 needed")
        if self.reapply_margin is not None and not self.reapply_margin > 0:
            raise ValueError(f"reapply_margin {self.reapply_margin!r} must be > 0 or None")
        for key in ("release_lead", "hold_lead"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{key} {value!r} must be a finite number >= 0")
        if self.release_raise is not None and not (self.release_raise > 1
                                                   and math.isfinite(self.release_raise)):
            raise ValueError(f"release_raise {self.release_raise!r} must be a finite factor > 1 "
                             "or None")
        if not 0 < self.release_slip_max < 1:
            raise ValueError(f"release_slip_max {self.release_slip_max!r} must be in (0, 1)")
        if not -1 < self.fallback_slip < 0:
            raise ValueError(f"fallback_slip {self.fallback_slip!r} must be in (-1, 0)")

    def reset(self, context: ControlContext) -> None:
        v = context.vehicle
        self._ctx = context
        self._sc = SpeedConditioner(v, context.dt)
        self._brake = parse_actuator(context.actuator if self.model_actuator else "ideal")
        self._brake.reset(context.dt, context.u_max)
        # how far ahead a release looks [s]: the told brake's dead time and lag
        self._lead = self.release_lead * (getattr(self._brake, "dead", 0.0)
                                          + getattr(self._brake, "tau", 0.0))
        self._floor = v.R * self.floor_friction * v.static_axle_loads[0] / 2.0
        self._releasing = False
        self._ceiling = math.inf                   # the re-apply ceiling [N m]
        self._slow = False                         # a release on this road spun up slowly
        self._slow_t = -math.inf                  # when it ended
        self._stalled_for = 0.0
        self._releases = 0
        self._lessons = 0                          # releases that showed the peak
        self._gripped = 0                          # times the road gripped past it
        self._shown_slip = math.inf               # slip of the peak the wheel showed
        self._peak_seen_t = math.inf              # when the wheel last showed its peak
        self._peak_mu = math.inf                  # the friction it showed there [-]
        # the most friction shown braked [-] and when; older than peak_memory, the
        # next reading takes its place
        self._mu_braked = -math.inf
        self._mu_braked_t = -math.inf
        # the friction shown over the last braked periods (its least: no transient)
        self._mu_recent = deque(maxlen=max(1, round(BRAKED_WINDOW / context.dt)))
        self._release_slip = self.slip_release    # the start before lessons (raised)
        self._no_peak_t = -math.inf               # when a release last showed no peak
        self._fallback_t = -math.inf              # the last period on the fallback [s]
        self._seeker = copy.copy(self.fallback_seek)   # (its own state, per run)
        self.diagnostics = dict.fromkeys(self.fields, 0.0)

    def apply(self, measurement: Measurement, proposed: float, lost: bool = False,
              noise: float = 1.0) -> float:
        """The torque to apply [N m] given the controller's ``proposed`` one; ``lost``:
        the controller declares its estimate lost, and the guard brakes on its own
        (the fallback's slip law, whatever the controller asks); ``noise``: the
        measured slip's standard deviation over the data sheet's (the fault handling
        holding a sensor noisier than its sheet; at least 1), which widens
        ``slip_noise_speed`` by as much."""
        sc, t, dt = self._sc, measurement.t, self._ctx.dt
        # the torque the wheel got over the last period, and the brake's state now
        applied = self._brake.apply(measurement.u_prev) if measurement.k > 0 else 0.0
        reached = self._brake.torque
        sc.update(measurement.y, applied)
        gripped = not self._releasing and sc.mu > 2.0 * self._peak_mu + 0.1   # (False: inf)
        self._gripped += int(gripped)
        if gripped or (not self._releasing and t - self._peak_seen_t > self.peak_memory):
            # the road has changed (it grips better), or may have: forget where the peak
            # was; the ceiling, and the friction that tells a better road, only when it
            # grips better (the ceiling grows anyway)
            self._peak_seen_t = self._shown_slip = math.inf
            if gripped:
                self._ceiling = self._peak_mu = math.inf
                self._release_slip = self.slip_release
            self._slow = False
        if self._slow and not self._releasing and t - self._slow_t > self.peak_memory:
            self._slow = False             # a slow release is forgotten as a lesson is
        u = proposed
        fallback = False
        if sc.U > self.min_speed:
            if self._releasing and sc.U <= self.crawl_speed:
                self._releasing = False
            start = self._start_slip if sc.U > self.lock_speed else self.slip_locked
            if (not self._releasing and sc.U > self.crawl_speed
                    and sc.kappa < -max(start, max(noise, 1.0) * self.slip_noise_speed / sc.U)):
                self._releasing = True
                self._releases += 1
                self._u_start = reached
                self._release_t = t
                self._mu_start = self._mu_max = math.inf
                self._mu_trace = []
                self._mu_recent.clear()
            elif not self._releasing:
                self._note_braked(sc.mu, t)
            if self._releasing:
                # The friction estimate follows the wheel's acceleration through a
                # 10 Hz filter: the torque's drop shows in it for a few tens of ms.
                if t - self._release_t >= 0.05:
                    # The rise is counted from the lowest mu of the release (what the
                    # filter still holds of the braked wheel before it fades; a
                    # negative mu is its lag).
                    if sc.mu < self._mu_start:
                        self._mu_start = self._mu_max = max(sc.mu, 0.0)
                        self._kappa_at_max = sc.kappa
                    if sc.mu > self._mu_max:
                        self._mu_max, self._kappa_at_max = sc.mu, sc.kappa
                    self._mu_trace.append(sc.mu)
                # The rise must pass 0.03 at least: the noise of mu, about 0.01 (1 sigma).
                rose = (self._mu_max - self._mu_start
                        > max(self.peak_rise * self._mu_start, 0.03))   # (False while inf)
                over_the_peak = rose and sc.mu < self.recover_fraction * self._mu_max
                rate = self._recovery_rate(sc)
                if sc.kappa + self._lead * rate > -self.slip_recover or over_the_peak:
                    self._releasing = False
                    if t - self._release_t >= self.learn_time:
                        self._slow, self._slow_t = True, t
                    taught = over_the_peak or (t - self._release_t >= self.learn_time
                                               and self._rose_to_the_end())
                    if not (taught or rose) and sc.U > self.lock_speed:
                        self._no_peak(t)
                    if taught:
                        if 2.0 * -self._kappa_at_max < self.slip_release:
                            self._release_slip = self.slip_release   # a peak it catches
                        # the wheel has shown where the peak is (or that it is nearer)
                        self._shown_slip = min(self._shown_slip, -self._kappa_at_max)
                        # the road's peak friction is at least what the wheel showed,
                        # in the release and braked before it (a slow spin-up reads it
                        # behind the peak)
                        self._peak_seen_t = t
                        self._peak_mu = max(self._mu_max, self._mu_braked
                                            if t - self._mu_braked_t <= self.peak_memory
                                            else -math.inf)
                        self._lessons += 1
                    ceiling = self.hold_factor * self._u_start
                    if math.isfinite(self._mu_max) and self.reapply_margin is not None:
                        carried = (self._mu_max * self._ctx.vehicle.R
                                   * sc.load_at_friction(self._mu_max))
                        if self._u_start <= self._floor:
                            # begun at no torque (the controller had cut it): the tyre's
                            # torque is the only measure of what it carries
                            ceiling = carried
                        ceiling = min(ceiling, self.reapply_margin * carried)
                    # (never below the floor)
                    self._ceiling = max(ceiling, self._floor)
                elif sc.kappa + self.hold_lead * self._lead * rate > -self.slip_recover:
                    # (told of a lagging brake, the wheel spins up fast enough: hold_lead)
                    u = min(u, reached)        # hold the brake where it is
                else:
                    u = min(u, self.release_factor * measurement.u_prev)
            if not self._releasing:
                # Pressed against, it grows; not below lock_speed after a slow release,
                # where the measured slip no longer shows a peak at a slip of 0.02
                # (noise 0.16 m/s over U) and a relapse costs a second.
                if measurement.u_prev >= 0.9 * self._ceiling and (sc.U > self.lock_speed
                                                                  or not self._slow):
                    self._ceiling *= 2.0 ** (dt / self.reapply_doubling)
                u = min(u, self._ceiling)
                self._stalled_for = self._stalled_for + dt if proposed < self._floor else 0.0
                if lost:                                # whatever the controller asks
                    fallback = True
                    u = self._fallback_torque(sc, t)
                    if sc.kappa > -self._peak_slip:
                        u = max(u, self._floor)
                elif sc.kappa > -self._peak_slip:       # not past the peak: brake at least this
                    if self._stalled_for >= self.stall_time:
                        fallback = True
                        u = max(u, self._fallback_torque(sc, t))
                    u = max(u, self._floor)
        else:
            # Below min_speed the slip means nothing and ABS steps aside: a controller
            # lost or stalled there gets the full brake, as the driver's pedal would
            # (a lock at walking pace is harmless; the plant has no rolling resistance,
            # so a car left unbraked at 0.9 m/s would roll on for good: 0.9.26, by hand).
            self._stalled_for = self._stalled_for + dt if proposed < self._floor else 0.0
            if lost or self._stalled_for >= self.stall_time:
                fallback = True
                u = self._ctx.u_max
        u = min(max(u, 0.0), self._ctx.u_max)
        self.diagnostics = {"guard_release": float(self._releasing),
                            "guard_fallback": float(fallback),
                            "guard_releases": float(self._releases),
                            "guard_lessons": float(self._lessons),
                            "guard_gripped": float(self._gripped)}
        return u

    def _recovery_rate(self, sc) -> float:
        """The front slip's rate of recovery [1/s]: its rate
        (:func:`~dcee_abs.control.slip_law.slip_rate`, eq. 9 differentiated, the car
        slowing at the conditioner's deceleration) when positive, else 0; 0 too with no
        lead (the ideal brake), where nothing looks ahead."""
        if self._lead <= 0.0:
            return 0.0
        return max(slip_rate(sc.kappa, sc.domega_f, sc.U, -sc.decel, self._ctx.vehicle.R), 0.0)

    def _predicted_slip(self, sc) -> float:
        """The front slip [-] ``self._lead`` seconds ahead while it recovers: the slip now
        plus ``self._lead`` times :meth:`_recovery_rate`."""
        return sc.kappa + self._lead * self._recovery_rate(sc)

    def _no_peak(self, t: float) -> None:
        """A release that showed no peak ended at ``t`` [s]: the second within
        ``peak_memory`` while no lesson is held raises the release slip
        (``release_raise``)."""
        if self.release_raise is None or math.isfinite(self._shown_slip):
            return
        if t - self._no_peak_t <= self.peak_memory:
            self._release_slip = min(self._release_slip * self.release_raise,
                                     max(self.release_slip_max, self.slip_release))
        self._no_peak_t = t

    @property
    def _peak_slip(self) -> float:
        """Slip below which the floor may act [-]: the peak's shown, at most ``slip_recover``."""
        return min(self.slip_recover, self._shown_slip)

    @property
    def _start_slip(self) -> float:
        """Slip that starts a release above ``lock_speed`` [-]: twice the peak's shown, at
        most ``slip_release`` (or its raise, ``release_raise``)."""
        return min(self._release_slip, 2.0 * self._shown_slip)

    def _fallback_torque(self, sc, t: float) -> float:
        """The fallback's torque at time ``t`` [s] [N m]: the baselines' slip law holding
        0.8 of ``slip_recover``, or of the peak's slip the wheel has shown if less
        (``fallback_slip`` if that is less still); with ``fallback_seek``, the seeker's
        slip, which a spell starts from ``fallback_slip`` or 0.8 of the peak's slip shown."""
        seek = self._seeker
        if seek is None:
            target = max(self.fallback_slip, -0.8 * self._peak_slip)
        else:
            if t - self._fallback_t > 1.5 * self._ctx.dt:          # a new spell
                seek.restart(t, min(-self.fallback_slip, 0.8 * self._shown_slip))
            target = -seek.update(t, sc.mu)
        self._fallback_t = t
        return slip_tracking_torque(sc.kappa, target, sc.U, -sc.decel, sc.Fx, self._ctx.vehicle)

    def _note_braked(self, mu: float, t: float) -> None:
        """Take the friction ``mu`` [-] the wheel shows braked at ``t`` [s]: once it has
        held for :data:`BRAKED_WINDOW` (its least over that time), the most of such
        readings within ``peak_memory`` is kept; an older one gives way to the next."""
        self._mu_recent.append(mu)
        if len(self._mu_recent) == self._mu_recent.maxlen:
            held = min(self._mu_recent)
            if held >= self._mu_braked or t - self._mu_braked_t > self.peak_memory:
                self._mu_braked, self._mu_braked_t = held, t

    def _rose_to_the_end(self) -> bool:
        """Whether the friction the wheel showed rose to the end of this release: its
        mean over the last quarter passes the first half's by half, and by 0.005 (the
        means, over a tenth of a second and more, are sure to about 0.002)."""
        trace = self._mu_trace
        n = len(trace)
        if n < 8:
            return False
        first = sum(trace[: n // 2]) / (n // 2)
        last = sum(trace[3 * n // 4:]) / (n - 3 * n // 4)
        return last > first + 0.005 and last > 1.5 * max(first, 0.0)

