"""Fault handling between the sensors and a controller: check, declare, keep braking.

A production ABS watches its own sensors: it rejects a reading no wheel can
produce, declares a sensor failed when its readings stop making sense, warns,
and then brakes plainly rather than leave the car without brakes (SPEC 12).
:class:`FaultHandler` does that for any controller, in two calls per period:
:meth:`FaultHandler.check` takes the raw measurement and returns it with the
readings it does not trust made missing (NaN), and :meth:`FaultHandler.command`
takes the controller's torque and returns the torque to send.

**Checks** (:class:`SensorMonitor`), on ``[U, omega_f, omega_r]``:

* *missing*: NaN for ``missing_time``; declared while it lasts, cleared when
  readings return;
* *stuck*: the very same reading for ``stuck_time``; a Gaussian sensor never
  repeats itself to the last bit, so a repeated reading is dropped at once;
  latched.  A toothed ring's reading is held between edges, so its wheel
  signals pass through these checks and the outlier test unchanged; instead
  :attr:`SensorMonitor.variance_scale` says, each period, how much less sure
  each ring reading is than the data sheet's noise (its age and the wheel's
  acceleration: :class:`~dcee_abs.control.signals.RingReadingVariance`), for
  the filter's likelihood;
* *outlier*: a reading further from the last accepted one than ``outlier_sigma``
  noise deviations plus what the car can do in between (deceleration of
  ``max_deceleration``, wheel acceleration of brake torque and peak friction
  over the wheel's inertia) is dropped and counted; ``missing_time`` of them in
  a row declares the signal *implausible* (latched);
* *start vote*: the car starts rolling freely, so ``U``, ``omega_f R`` and
  ``omega_r R`` agree at the first reading, and ``U`` and ``omega_r R`` over the
  first ``vote_samples`` (the rear wheels roll freely all along); one that
  differs from both others (by ``vote_sigma`` standard deviations of the
  averages and ``vote_rel`` of the speed) while they agree is *biased*; it is
  corrected by the ratio found (as an ECU calibrates its wheel radii), counts
  as declared, and :attr:`SensorMonitor.recalibrated` tells the controller
  that what it has seen so far was wrong;
* *noise*: a signal's noise variance, from its second differences, above
  ``noise_ratio`` times the data sheet's makes it *noisy*; it is still used,
  with :attr:`SensorMonitor.noise_scale` (for the filter's likelihood);
* *disagreement*: the rear wheels roll freely under front braking, so ``U``
  and ``omega_r R`` agree, and a braked front wheel is never faster than the
  body.  Their differences are averaged (``agree_tau``); ``U`` against
  ``omega_r R`` beyond ``agree_tol`` (or ``agree_rel`` of the speed) for
  ``agree_time`` declares the pair failed, or only one of them: the lower if
  the front wheel is faster than it (the front wheel is never faster than the
  body), or the one whose readings have just changed step (a bias that began);
  ``omega_f R`` faster than both declares the front wheel *implausible*.

A declared signal is made missing for the controller (the lower layers handle
missing readings: the filter predicts, a car without body speed takes it from
the rear wheels).  **Fallback**: when the front wheel speed, or every body-speed
reading (``U`` and ``omega_r``), is declared failed the controller can no
longer see slip, and the handler sends its own torque: ``fallback_fraction``
of the mean torque of the last ``memory`` seconds, and never less than the
torque of ``floor_friction``.  An ABS works about the peak of the curve, so
its mean torque is about the peak force times the radius (the wheel's own
acceleration averages out), and a torque below the peak holds the wheel on
the stable side of the curve.  (The friction the wheels show from their
acceleration, which the baselines use, was tried first: its largest value in
half a second was 0.54 on snow, peak 0.30, under DCEE's torque steps, and the
wheel locked.)  The controller keeps running on what is left,
so it takes over again when a missing signal returns.

Its record (:attr:`FaultHandler.fields`): ``fault_U``, ``fault_omega_f``,
``fault_omega_r`` (codes of :data:`STATUS`), ``fault_declared`` (0/1, any
signal declared), ``fallback`` (0/1) and ``outliers`` (a running count).
With all four brakes (``ControlContext.brakes == "all"``) the rear wheels slip
and are no reference: the disagreement checks leave ``omega_r`` out (the
front wheel faster than ``U`` alone declares it implausible), and the fallback
brakes the rear axle too, at the same share of its own recent torque.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..vehicle._kernels import force_with_load_transfer
from .base import ControlContext, Measurement
from ..errors import InputError
from ..sensors import make_sensors
from .signals import RingReadingVariance, SpeedConditioner

#: Status of a signal and its code in the diagnostics.
STATUS = {"ok": 0.0, "missing": 1.0, "stuck": 2.0, "implausible": 3.0, "disagree": 4.0,
          "biased": 5.0, "noisy": 6.0, "absent": 7.0}
#: Statuses for which the reading is not used ("absent": the car has no such sensor,
#: which is not a fault).
UNUSABLE = ("missing", "stuck", "implausible", "disagree", "absent")
#: Statuses that stay to the end of the run.
LATCHED = ("stuck", "implausible", "disagree", "absent")
SIGNALS = ("U", "omega_f", "omega_r")


@dataclass
class SensorMonitor:
    """Plausibility checks on ``[U, omega_f, omega_r]`` (module doc).

    Parameters
    ----------
    missing_time : float
        Missing (or rejected) for this long declares a signal [s].
    stuck_time : float
        The same reading for this long declares it stuck [s].
    outlier_sigma : float
        Jump from the last accepted reading that is an outlier, in noise
        standard deviations (beyond what the car can do in between) [-].
    max_deceleration : float
        Largest body deceleration the car can have [m/s^2] (1.6 g of the
        world's best road, with margin).
    vote_samples : int
        Readings of the start vote [-].
    vote_sigma, vote_rel : float
        Disagreement in the vote that declares a bias: standard deviations of
        the averaged difference [-], plus a fraction of the speed [-].
    agree_tol, agree_rel, agree_tau, agree_time : float
        Disagreement of the averaged differences [m/s] or fraction of the speed
        [-], whichever larger; the averaging time constant [s]; how long it
        must last [s].
    min_speed : float
        Body speed below which no new disagreement is declared [m/s].
    step_window, step_sigma : float
        When ``U`` and ``omega_r R`` disagree, the one of them that shows a step
        (line plus step fitted over ``step_window`` [s], the step above
        ``step_sigma`` standard errors [-], the other's below half of it) is
        the one declared; without such evidence, both.
    noise_ratio, noise_window : float
        A signal whose noise variance, estimated from its second differences
        (``y_k - 2 y_{k-1} + y_{k-2}`` has variance 6 sigma^2; their median
        square over ``noise_window`` [s]), exceeds ``noise_ratio`` times the
        data sheet's for ``agree_time`` is *noisy*: still used, and
        :attr:`noise_scale` says by how much its variance is larger (the
        filter widens its likelihood).
    """

    missing_time: float = 0.03
    stuck_time: float = 0.02
    outlier_sigma: float = 6.0
    max_deceleration: float = 25.0
    vote_samples: int = 10
    vote_sigma: float = 5.0
    vote_rel: float = 0.01
    agree_tol: float = 0.4
    agree_rel: float = 0.03
    agree_tau: float = 0.03
    agree_time: float = 0.05
    min_speed: float = 2.0
    noise_ratio: float = 4.0
    noise_window: float = 0.05
    step_window: float = 0.2
    step_sigma: float = 6.0
    outliers: int = field(default=0, init=False)

    def __post_init__(self):
        positive = ("missing_time", "stuck_time", "outlier_sigma", "max_deceleration",
                    "vote_sigma", "agree_tol", "agree_tau", "agree_time")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}={getattr(self, name)!r} must be > 0")
        if int(self.vote_samples) != self.vote_samples or self.vote_samples < 1:
            raise ValueError(f"vote_samples={self.vote_samples!r} must be an integer >= 1")

    def reset(self, context: ControlContext) -> None:
        v = context.vehicle
        self._dt = context.dt
        self._R = v.R
        self._sigma = [math.sqrt(float(x)) for x in context.noise_variance]
        # What a signal can do in one second: the body's deceleration, and a wheel
        # driven by full brake torque plus the peak force of the best road (1.6)
        # under the front load of that deceleration.
        Fz = v.m * v.g * (v.lever_front + 1.6 * v.h) / (2.0 * v.L)
        wheel = (context.u_max + v.R * 1.6 * Fz) / v.I_w
        self._rate = [self.max_deceleration, wheel, self.max_deceleration / v.R]
        self._rear_braked = context.brakes == "all"
        teeth = ring_teeth(context.wheel_sensor)
        wheels = teeth is None                    # a ring's reading holds
        self._checked = [True, wheels, wheels]
        self._rings = [None] + [None if wheels else RingReadingVariance(
            teeth, context.dt, float(context.noise_variance[i])) for i in (1, 2)]
        #: Per measurement: each reading's variance over the data sheet's (toothed rings:
        #: the age of the reading; None with sensors whose readings are all fresh).
        self.variance_scale = None if wheels else [1.0, 1.0, 1.0]
        #: Per measurement: what to add to each reading for the filter [rad/s] (toothed
        #: rings: the wheel's change since the reading was true,
        #: :meth:`~dcee_abs.control.signals.RingReadingVariance.extrapolated`; None
        #: with fresh readings).
        self.reading_shift = None if wheels else [0.0, 0.0, 0.0]
        #: Per measurement: the window each ring reading averages
        #: (:meth:`~dcee_abs.control.signals.RingReadingVariance.window`, None for a
        #: fresh reading) and its variance over the data sheet's as that window's mean
        #: (None with fresh readings).
        self.windows = None if wheels else [None, None, None]
        self.window_scale = None if wheels else [1.0, 1.0, 1.0]
        self.status = ["ok" if context.body_speed else "absent", "ok", "ok"]
        self.scale = [1.0, 1.0, 1.0]
        self.noise_scale = [1.0, 1.0, 1.0]
        self.noise_changed = False                # set in the period a noise ratio is found
        self.outliers = 0
        nan = math.nan
        self._last = [nan, nan, nan]             # last accepted raw reading
        self._t_last = [0.0, 0.0, 0.0]
        self._prev = [nan, nan, nan]             # last raw reading
        self._same = [0.0, 0.0, 0.0]             # time the raw reading has not changed [s]
        self._absent = [0.0, 0.0, 0.0]           # time missing or rejected in a row [s]
        self._vote = []
        self._hist = [[nan, nan], [nan, nan], [nan, nan]]   # two accepted readings before
        self._d2 = [deque(maxlen=max(int(round(self.noise_window / context.dt)), 10))
                    for _ in range(3)]           # squared second differences
        self._noisy_for = [0.0, 0.0, 0.0]
        self._diff = None                        # averaged U - wr R, wf R - U, wf R - wr R
        self._disagree_for = [0.0, 0.0, 0.0]
        self._agree_gain = 1.0 - math.exp(-self._dt / self.agree_tau)
        self._body = deque(maxlen=max(int(round(self.step_window / context.dt)), 20))
        self.declared_at = math.inf
        self.recalibrated = False
        self._k = 0                              # readings taken

    def usable(self, i: int) -> bool:
        """Whether signal ``i`` (0 U, 1 omega_f, 2 omega_r) is used now."""
        return self.status[i] not in UNUSABLE

    def check(self, t: float, y) -> np.ndarray:
        """The measurement with untrusted readings made NaN and biased ones corrected."""
        dt, eps, nan = self._dt, 1e-12, math.nan
        self.recalibrated = self.noise_changed = False
        self._k += 1
        raw = np.asarray(y, dtype=float).tolist()
        out = list(raw)
        for i in range(3):
            x = raw[i]
            status = self.status[i]
            if status in LATCHED:
                out[i] = nan
                continue
            ring = self._rings[i]
            if ring is not None:                 # how old the ring's reading is
                var = ring.variance(t, x)
                self.variance_scale[i] = var / ring.sheet if ring.sheet > 0 and var == var else 1.0
                shift = ring.extrapolated(t, x) - x
                self.reading_shift[i] = shift if shift == shift else 0.0
                self.windows[i] = ring.window(t, x)
                wvar = ring.window_variance(t, x)
                self.window_scale[i] = (wvar / ring.sheet if ring.sheet > 0 and wvar == wvar
                                        else 1.0)
            if not math.isfinite(x):
                self._absent[i] += dt
                self._same[i] = 0.0
                self._prev[i] = nan
                out[i] = nan
                if self._absent[i] >= self.missing_time - eps:
                    self._declare(i, "missing", t)
                continue
            if status == "missing":
                self.status[i] = "ok" if self.scale[i] == 1.0 else "biased"
            checked = self._checked[i]
            self._same[i] = self._same[i] + dt if x == self._prev[i] else 0.0
            self._prev[i] = x
            if checked and self._same[i] > 0.0:     # a noisy reading never repeats itself
                if self._same[i] >= self.stuck_time - eps:
                    self._declare(i, "stuck", t)
                out[i] = nan
                continue
            last = self._last[i]
            if checked and math.isfinite(last):
                reach = (self.outlier_sigma * math.sqrt(2.0 * self.noise_scale[i])
                         * self._sigma[i] + self._rate[i] * (t - self._t_last[i]))
                if abs(x - last) > reach:
                    self.outliers += 1
                    self._absent[i] += dt
                    out[i] = nan
                    if self._absent[i] >= self.missing_time - eps:
                        self._declare(i, "implausible", t)
                    continue
            self._absent[i] = 0.0
            self._last[i], self._t_last[i] = x, t
            out[i] = x * self.scale[i]
            if checked:
                self._watch_noise(i, x, t)
        if len(self._vote) < self.vote_samples:
            self._vote.append(list(out))
            if len(self._vote) == self.vote_samples:
                self._start_vote(t, out)
        else:
            self._watch_agreement(t, out)
        return np.array(out)

    def _watch_noise(self, i: int, x: float, t: float) -> None:
        """The noise variance from second differences: their median square over the
        last ``noise_window`` (a median, so that the wheel's own jolts, a brake
        torque step, do not count as noise), every tenth reading."""
        h = self._hist[i]
        if math.isfinite(h[0]) and math.isfinite(h[1]):
            d2 = x - 2.0 * h[1] + h[0]
            q = self._d2[i]
            q.append(d2 * d2)
            if len(q) == q.maxlen and (self._k + i) % 10 == 0:
                # median of chi^2(1) is 0.455: var(d2) = 6 sigma^2
                ordered = sorted(q)
                ratio = ordered[len(ordered) // 2] / (0.455 * 6.0 * max(self._sigma[i] ** 2,
                                                                         1e-12))
                self._noisy_for[i] = (self._noisy_for[i] + 10 * self._dt
                                      if ratio > self.noise_ratio else 0.0)
                if self._noisy_for[i] >= self.agree_time - 1e-12 and self.status[i] == "ok":
                    self._declare(i, "noisy", t)
                    self.noise_scale[i] = ratio
                    self.noise_changed = True
        h[0], h[1] = h[1], x

    def _start_vote(self, t: float, out: list) -> None:
        """The free-rolling start: the odd one of three agreeing speeds is biased.

        ``U`` and ``omega_r R`` roll freely all through the stop and are averaged
        over the vote; the front wheel rolls freely only at the very first
        reading, before any torque, so it votes with that one.
        """
        R = self._R
        v = np.array(self._vote)
        if not np.isfinite(v).any(axis=0).all():       # a signal never read: no vote
            return
        U, wr = np.nanmean(v[:, 0]), np.nanmean(v[:, 2]) * R          # [m/s]
        wf = v[0, 1] * R
        if not (np.isfinite([U, wr, wf]).all() and min(U, wr, wf) > self.min_speed):
            return
        n = len(self._vote)
        sd = np.array(self._sigma) * np.array([1.0 / math.sqrt(n), R, R / math.sqrt(n)])
        speeds = np.array([U, wf, wr])

        def apart(a, b):
            tol = (self.vote_sigma * math.hypot(sd[a], sd[b])
                   + self.vote_rel * max(speeds[a], speeds[b]))
            return abs(speeds[a] - speeds[b]) > tol

        for odd in range(3):
            a, b = [j for j in range(3) if j != odd]
            if apart(odd, a) and apart(odd, b) and not apart(a, b):
                wa, wb = sd[a] ** -2, sd[b] ** -2            # the better reference counts more
                self.scale[odd] = float((wa * speeds[a] + wb * speeds[b]) / (wa + wb)
                                        / speeds[odd])
                self._declare(odd, "biased", t)
                out[odd] *= self.scale[odd]
                self._last[odd] = math.nan               # the outlier test restarts
                self.recalibrated = True
                break

    def _watch_agreement(self, t: float, y: list) -> None:
        """Averaged differences of the body speeds and the front wheel (module doc)."""
        R, dt, isf = self._R, self._dt, math.isfinite
        # A braked rear wheel slips: it is no reference speed (all brakes).
        U, wf, wr = y[0], y[1] * R, (math.nan if self._rear_braked else y[2] * R)
        self._body.append((U, wr))
        d = (U - wr, wf - U, wf - wr)
        ok = (isf(d[0]), isf(d[1]), isf(d[2]))
        if self._diff is None:
            self._diff = [d[j] if ok[j] else 0.0 for j in range(3)]
        diff, a = self._diff, self._agree_gain
        for j in range(3):
            if ok[j]:
                diff[j] += a * (d[j] - diff[j])
        speed = max(U if isf(U) else -1.0, wr if isf(wr) else -1.0)
        if not speed > self.min_speed:
            self._disagree_for = [0.0, 0.0, 0.0]
            return
        tol = max(self.agree_tol, self.agree_rel * speed)
        # Pair 0: U against wr R (either sign); pairs 1, 2: the front wheel faster.
        far = (abs(diff[0]) > tol, diff[1] > tol, diff[2] > tol)
        due = []
        for j in range(3):
            self._disagree_for[j] = self._disagree_for[j] + dt if far[j] and ok[j] else 0.0
            due.append(self._disagree_for[j] >= self.agree_time - 1e-12)
        if due[0]:
            low = 2 if diff[0] > 0 else 0                # the slower of U and wr R
            if (diff[2] if low == 2 else diff[1]) > tol:
                self._declare(low, "disagree", t)        # the front wheel outran it
                return
            jumped = self._which_jumped()
            if jumped is not None:
                self._declare(jumped, "disagree", t)     # it changed step, the other did not
            else:
                self._declare(0, "disagree", t)
                self._declare(2, "disagree", t)
        elif due[1] and (due[2] or self._rear_braked):
            self._declare(1, "implausible", t)

    def _which_jumped(self) -> int | None:
        """Of ``U`` and ``omega_r``, the one whose recent readings show a step.

        Each is fitted over the last ``step_window`` seconds by a line plus a
        step at the best place; the step in standard errors is its evidence.
        One above ``step_sigma`` with the other below half of it is the one
        that jumped (a bias that began now); else None.
        """
        body = np.array(self._body, dtype=float)
        if body.shape[0] < 20:
            return None
        t = np.arange(body.shape[0]) * self._dt
        sd = (self._sigma[0], self._sigma[2] * self._R)
        evidence = [_step_evidence(t, body[:, j], sd[j]) for j in range(2)]
        for j, other in ((0, 1), (1, 0)):
            if evidence[j] > self.step_sigma and evidence[other] < 0.5 * self.step_sigma:
                return 0 if j == 0 else 2
        return None

    def _declare(self, i: int, status: str, t: float) -> None:
        if self.status[i] != status:
            self.status[i] = status
            self.declared_at = min(self.declared_at, t)


def _step_evidence(t: np.ndarray, y: np.ndarray, sd: float) -> float:
    """Largest step in ``y`` (over a line in ``t``) in standard errors, noise ``sd``."""
    ok = np.isfinite(y)
    t, y = t[ok], y[ok]
    n = t.size
    if n < 20:
        return 0.0
    best = 0.0
    for c in range(10, n - 5, 2):                 # a step at sample c
        X = np.column_stack([np.ones(n), t, (np.arange(n) >= c).astype(float)])
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        se = sd * math.sqrt(np.linalg.inv(X.T @ X)[2, 2])
        best = max(best, abs(coef[2]) / se)
    return best


def ring_teeth(wheel_sensor: str) -> int | None:
    """The teeth of the wheel sensor a text names (the sensors' own parser), None for
    one without a ring, or one of the user's own that the parser does not know."""
    try:
        return getattr(make_sensors(wheel_sensor), "teeth", None)
    except InputError:
        return None


class _RunningMean:
    """The mean of the last ``n`` values pushed (0 before any), kept as a running sum."""

    def __init__(self, n: int) -> None:
        self._q = deque(maxlen=n)
        self._sum = 0.0

    def push(self, x: float) -> None:
        q = self._q
        if len(q) == q.maxlen:
            self._sum -= q[0]
        q.append(x)
        self._sum += x

    @property
    def mean(self) -> float:
        return self._sum / len(self._q) if self._q else 0.0


#: The handler's record when a controller runs without one.
NO_FAULT_RECORD = dict.fromkeys(("fault_U", "fault_omega_f", "fault_omega_r", "fault_declared",
                                 "fallback", "outliers"), 0.0)


@dataclass
class FaultHandler:
    """Sensor checks and the braking fallback for any controller (module doc).

    Parameters
    ----------
    monitor : SensorMonitor, optional
        The checks (default: its defaults).
    fallback_fraction : float
        Share of the mean brake torque of the last ``memory`` seconds that the
        fallback brakes with [-].
    memory : float
        How far back that mean goes [s].
    floor_friction : float
        The fallback brakes at least at this friction [-] (SPEC 11's lowest peak).
    """

    monitor: SensorMonitor = field(default_factory=SensorMonitor)
    fallback_fraction: float = 0.85
    memory: float = 0.5
    floor_friction: float = 0.05
    diagnostics: dict = field(default_factory=dict, init=False)

    fields = tuple(NO_FAULT_RECORD)

    def __post_init__(self):
        if not 0 < self.fallback_fraction <= 1:
            raise ValueError(f"fallback_fraction {self.fallback_fraction!r} must be in (0, 1]")
        if not (self.memory > 0 and self.floor_friction >= 0):
            raise ValueError("memory > 0 s and floor_friction >= 0 needed")

    def reset(self, context: ControlContext) -> None:
        self._ctx = context
        self.monitor.reset(context)
        n = max(int(round(self.memory / context.dt)), 1)
        self._torques = _RunningMean(n)          # the torques of the last memory [N m]
        self._torques_rear = _RunningMean(n)     # (all brakes: the rear axle's)
        self._fallback_rear = None
        self._fallback_u = None
        self._blind = False
        self.diagnostics = dict.fromkeys(self.fields, 0.0)

    def check(self, measurement: Measurement) -> Measurement:
        """The measurement the controller should see."""
        m = self.monitor
        y = m.check(measurement.t, measurement.y)
        self._blind = not m.usable(1) or not (m.usable(0) or m.usable(2))
        if not self._blind:
            self._torques.push(measurement.u_prev)
            self._fallback_u = None
            if self._ctx.brakes == "all":
                self._torques_rear.push(measurement.u_prev_rear)
                self._fallback_rear = None
        return Measurement(measurement.k, measurement.t, y, measurement.u_prev, measurement.truth,
                           measurement.u_prev_rear)

    def command(self, proposed):
        """The torque to send [N m] given the controller's ``proposed`` one (with all
        brakes, a ``(front, rear)`` pair gives a pair)."""
        m = self.monitor
        u = proposed
        if self._blind:
            if self._fallback_u is None:
                shown = self._torques.mean
                self._fallback_u = max(self.fallback_fraction * shown,
                                       self.torque_at(self.floor_friction))
                shown = self._torques_rear.mean
                self._fallback_rear = self.fallback_fraction * shown
            u = (self._fallback_u if isinstance(proposed, (int, float))
                 else (self._fallback_u, self._fallback_rear))
        self.diagnostics = {"fault_U": STATUS[m.status[0]], "fault_omega_f": STATUS[m.status[1]],
                            "fault_omega_r": STATUS[m.status[2]],
                            "fault_declared": float(any(s not in ("ok", "absent")
                                                        for s in m.status)),
                            "fallback": float(self._blind), "outliers": float(m.outliers)}
        return u

    def torque_at(self, mu: float) -> float:
        """Torque per front wheel [N m] that brakes at friction ``mu`` on the front
        tyres, with the load transfer that braking gives."""
        v = self._ctx.vehicle
        F_X = force_with_load_transfer(-mu, 0.0, v.m * v.g, v.lever_front, v.lever_rear,
                                       v.L, v.h)           # total, negative braking [N]
        return float(min(-0.5 * F_X * v.R, self._ctx.u_max))


def fault_handler(option) -> FaultHandler | None:
    """A controller's ``fault_handling`` option as a handler: True (its defaults),
    False or None (none), or a :class:`FaultHandler` of one's own."""
    if option is True:
        return FaultHandler()
    if option is None or option is False:
        return None
    if not isinstance(option, FaultHandler):
        raise ValueError(f"fault_handling {option!r} must be a FaultHandler or a bool")
    return option


class HandledSteps:
    """For the controllers that read the sensors through the baselines' conditioner
    (CSP, Bisection, the rule-based ABS): ``_handle(option)`` in the constructor,
    ``_start(context)`` at the top of ``reset`` (the context kept, a fresh
    :class:`~dcee_abs.control.signals.SpeedConditioner` as ``_sc``, the handler
    reset), and ``step`` runs the controller's own ``_step`` behind its ``faults``
    handler (or alone when that is None), adding the handler's record to ``_diag``."""

    def _handle(self, option) -> None:
        self.faults = fault_handler(option)
        self._diag = dict.fromkeys(self.diagnostic_fields, 0.0)

    @property
    def diagnostics(self):
        return self._diag

    def _start(self, context: ControlContext) -> None:
        self._ctx = context
        self._sc = SpeedConditioner(context.vehicle, context.dt)
        if self.faults is not None:
            self.faults.reset(context)

    def step(self, measurement: Measurement) -> float:
        if self.faults is None:
            u = self._step(measurement)
            self._diag.update(NO_FAULT_RECORD)
            return u
        u = self.faults.command(self._step(self.faults.check(measurement)))
        self._diag.update(self.faults.diagnostics)
        return u
