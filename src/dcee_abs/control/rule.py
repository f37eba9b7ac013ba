"""A production-style ABS: the classic phase logic on wheel deceleration and slip.

Production anti-lock systems do not estimate the tyre curve; they cycle the
brake pressure between thresholds on the braked wheel's peripheral
acceleration ``a_w = R d(omega_f)/dt`` and its slip.  The cycle is the one that
the Bosch handbooks describe; no manufacturer publishes its numbers, and the
defaults are the winner of the study in ``docs/rule_abs.md`` (``a``, the
release slip, the re-apply level and the step; the other numbers are not
studied):

=====  ================  ====================================================
phase  name              what the torque does, and what ends the phase
=====  ================  ====================================================
1      build             rises at ``build_rate`` (the driver's full pedal)
                         until ``a_w < -a``
2      hold              held; the slip passing ``slip_release`` starts 3; the
                         deceleration easing above ``-a`` first (the wheel
                         was still stable) starts 1 again before the first
                         release (the deceleration was the torque rising,
                         ``first_build``), 7 after it
3      release           falls at ``release_rate`` until ``a_w > -a``; the
                         torque the wheel had when it began is remembered
                         (the torque that took it past its peak)
4      hold              held while the wheel re-accelerates; the wheel
                         decelerating past ``-a`` again with the slip past
                         ``slip_release`` starts 3 again (``rerelease``);
                         ``a_w > +A``
                         with the slip back below ``slip_release`` starts 5,
                         ``a_w < +a`` starts 7; still past
                         ``slip_release`` and not re-accelerating past ``+a``
                         for ``recover_time``: 3 again (a low road)
5      boost             rises at ``build_rate`` while ``a_w > +A`` (a high
                         road after a low one), then 6
6      hold              held until ``a_w < +a``, then 7
7      step              from 4 or 6: first at once back to ``reapply`` times
                         the remembered torque (the pressure memory of
                         production systems), then raised by ``step_fraction``
                         of it every ``step_period`` (held in between) until
                         ``a_w < -a``: then 3 at once (no hold: the peak was
                         found a cycle ago)
=====  ================  ====================================================

In the phases that raise the torque (1, 5, 6, 7) a slip past ``slip_lock``
above 15 km/h starts 3 whatever the deceleration: on a flat curve at low speed
a wheel can slide into lock decelerating less than ``a`` (0.9.5, by hand: an ice
curve at 5 m/s, 1.2 s of lock).  A hold (2, 4) holds the pressure where the
brake has it: with ``model_actuator`` the logic follows a copy of the brake it
is told of (``ControlContext.actuator``) and holds that copy's torque, not the
last command, which a lagging hydraulic brake has not reached (a real
valve closes on the pressure there is).  With the ideal brake the two are the
same.

Signals: the wheel acceleration is the slope of a straight line fitted to the
front wheel's readings over the last ``accel_window`` seconds (with the paper's
sensor noise, 0.7 rad/s at 1 kHz, a 30 ms window still leaves about 4 m/s^2 of
noise on ``a_w``; a derivative through first-order filters, as the baselines'
friction estimate uses, left about 28 m/s^2); the slip comes from the
baselines' conditioner (:class:`~dcee_abs.control.signals.SpeedConditioner`:
U, or the rear wheel without a body-speed sensor).  The torque commands are pressures in
effect; the hydraulic brake (``--actuator hydraulic``) limits their rate as a
real modulator does.  With the fault handling of the other controllers.

With all four brakes (``ControlContext.brakes == "all"``) the rear axle runs
the same logic on its own wheel speed and slip (select-low: both rear wheels
get the torque of the one nearer to locking; in this plant they are alike), as
production systems do (SPEC 13).  The slip then needs the body speed, which
the rear wheels no longer give: a car without a body-speed sensor is refused
(no reference-speed estimate yet).
"""

from __future__ import annotations

import copy
import math
from typing import ClassVar

import numpy as np

from .base import ControlContext, Measurement
from .fault_handling import FaultHandler, HandledSteps

#: Phase numbers, as in the module doc.
BUILD, HOLD, RELEASE, HOLD_ACC, BOOST, HOLD_BOOST, STEP = range(1, 8)
#: Body speed above which a slip past ``slip_lock`` releases [m/s] (15 km/h, the lock
#: rule's; below it the slip from noisy speeds is not worth a release).
LOCK_WATCH_SPEED = 15.0 / 3.6


class PhaseLogic:
    """The seven phases for one braked axle (module doc): torque from the wheel's
    peripheral acceleration and slip.  Settings as :class:`RuleBasedABS`'s."""

    def __init__(self, abs_: "RuleBasedABS", dt: float, u_max: float) -> None:
        self.s, self.dt, self.u_max = abs_, dt, u_max
        n = max(int(round(abs_.accel_window / dt)), 3)
        k = np.arange(n) - 0.5 * (n - 1)
        self._slope = k / (k @ k) / dt               # line fit: slope = w . readings [1/s]
        self._wheel = None                           # the last n wheel readings [rad/s]
        self.phase = BUILD
        self.u = 0.0
        self._since = 0.0                            # time in the present phase [s]
        self.memory = 0.0                            # torque when the wheel last went unstable [N m]
        self.brake = None                            # the brake's model, when told of it
        self._last = 0.0                             # the command sent last period [N m]

    def wheel_acceleration(self, omega: float) -> float:
        """Slope of the line through the last readings [rad/s^2] (a missing one
        repeats the one before)."""
        w = self._wheel
        if w is None:
            if not math.isfinite(omega):
                return 0.0
            self._wheel = w = np.full(self._slope.size, omega)
        w[:-1] = w[1:]
        w[-1] = omega if math.isfinite(omega) else w[-2]
        return float(self._slope @ w)

    def _enter(self, phase: int, remember: bool = True) -> None:
        s = self.s
        if phase == RELEASE and self.phase != HOLD_ACC and (remember or self.memory == 0.0):
            self.memory = self.applied()         # (the torque that took the wheel past its peak)
        if phase in (HOLD, HOLD_ACC) and self.brake is not None:
            # a hold keeps the pressure where the brake has it (this period's move kept)
            self.u = self.brake.torque + (self.u - self._last)
        if phase == STEP and self.phase in (HOLD_ACC, HOLD_BOOST) and s.reapply > 0:
            self.u = max(self.u, s.reapply * self.memory)   # back quickly near the last peak
        self.phase, self._since = phase, 0.0

    def applied(self) -> float:
        """The torque the wheel has [N m]: the brake model's, or the command."""
        return self.brake.torque if self.brake is not None else self.u

    def _step_size(self) -> float:
        s = self.s
        return s.step_fraction * self.memory if s.step_fraction > 0 and self.memory > 0 \
            else s.step_size

    def sent(self, command: float, first: bool) -> None:
        """Told the command that went to the brake last period [N m] (after the fault
        handling, which may have changed it): the brake's model follows it."""
        if self.brake is not None and not first:
            self.brake.apply(command)
        self._last = command

    def update(self, a_w: float, slip: float, speed: float = math.inf) -> float:
        """The torque [N m] after this period's wheel acceleration ``a_w`` [m/s^2],
        braking slip ``slip`` [-, positive braking] and body speed ``speed`` [m/s]."""
        s, dt = self.s, self.dt
        p = self.phase
        self._since += dt
        if p in (BUILD, BOOST, HOLD_BOOST, STEP) and slip > s.slip_lock \
                and speed > LOCK_WATCH_SPEED:
            # sliding in without a sharp deceleration: release, but keep the torque of
            # the last cycle (this one is far past the peak), if there was one
            self._enter(RELEASE, remember=False)
            p = RELEASE
        if p == BUILD:
            self.u += s.build_rate * dt
            if a_w < -s.a_minus:
                self._enter(HOLD)
        elif p == HOLD:
            if slip > s.slip_release:
                self._enter(RELEASE)
            elif a_w > -s.a_minus:
                # (before the first release the deceleration was the torque rising:
                # the peak is still ahead, build on)
                self._enter(BUILD if s.first_build and self.memory == 0.0 else STEP)
        elif p == RELEASE:
            self.u -= s.release_rate * dt
            if a_w > -s.a_minus:
                self._enter(HOLD_ACC)
        elif p == HOLD_ACC:
            if s.rerelease and a_w < -s.a_minus and slip > s.slip_release:
                self._enter(RELEASE)                # still falling away: release on
            elif a_w > s.A_plus and slip < s.slip_release:
                self._enter(BOOST)                  # (spinning up fast, and back in the stable range)
            elif a_w < s.a_plus and self._since > dt and slip < s.slip_release:
                self._enter(STEP)
            elif slip > s.slip_release and self._since >= s.recover_time \
                    and a_w < s.a_plus:
                self._enter(RELEASE)             # not recovering: a low road
        elif p == BOOST:
            self.u += s.build_rate * dt
            if a_w < s.A_plus:
                self._enter(HOLD_BOOST)
        elif p == HOLD_BOOST:
            if a_w < s.a_plus:
                self._enter(STEP)
        elif p == STEP:
            if a_w < -s.a_minus:
                self._enter(RELEASE)
            elif self._since >= s.step_period - 1e-12:
                self.u += self._step_size()
                self._since = 0.0
        self.u = min(max(self.u, 0.0), self.u_max)
        return self.u


class RuleBasedABS(HandledSteps):
    """Phase logic on wheel deceleration and slip (module doc).

    Parameters
    ----------
    a_minus : float
        Wheel deceleration threshold ``a`` [m/s^2] (``a_w < -a`` ends a build).
    a_plus : float
        Re-acceleration threshold ``+a`` [m/s^2].
    A_plus : float
        Strong re-acceleration threshold ``+A`` [m/s^2] (boosts the torque).
    slip_release : float
        Slip beyond which phase 2 releases [-].
    build_rate : float
        Torque rise in phases 1 and 5 [N m/s].
    release_rate : float
        Torque fall in phase 3 [N m/s].
    step, step_period : float
        Phase 7's torque step [N m] (used when ``step_fraction`` is 0 or before any
        release) and its period [s].
    recover_time : float
        Phase 4 releases again after this long without re-acceleration [s].
    accel_window : float
        Length of the line fit that gives the wheel acceleration [s].
    first_build : bool
        Before the first release, a hold that ends with the deceleration easing
        goes back to building at ``build_rate`` (default; False: to the steps of
        phase 7, the first version, which took 0.3 s to reach the peak on dry).
    reapply : float
        Phase 7 starts at once at this fraction of the torque the wheel had when
        the last release began [-] (0: no jump; default 0.9).
    step_fraction : float
        Phase 7's step as a fraction of that remembered torque [-] (0: the fixed
        ``step``; default 0.02, 2 % every ``step_period``).
    model_actuator : bool
        Holds keep the torque a copy of the told brake has reached, and the
        remembered torque is that copy's (default; module doc).
    slip_lock : float
        Slip past which a raising phase releases above 15 km/h [-] (default 0.4).
    rerelease : bool
        Phase 4 goes back to releasing when the wheel decelerates past ``-a`` again
        with the slip past ``slip_release`` (default; False: it holds until
        ``recover_time``, which after a short release held a wheel sliding into lock
        for 30 ms).
    fault_handling : FaultHandler or bool
        As for the other controllers (default on).
    """

    name: ClassVar[str] = "rule"
    needs_truth: ClassVar[bool] = False
    diagnostic_fields: ClassVar[tuple[str, ...]] = ("phase", "wheel_accel", "slip",
                                                    "phase_rear", "slip_rear",
                                                    *FaultHandler.fields)

    def __init__(self, a_minus: float = 25.0, a_plus: float = 3.0, A_plus: float = 20.0,
                 slip_release: float = 0.2, build_rate: float = 30000.0,
                 release_rate: float = 60000.0, step: float = 50.0,
                 step_period: float = 0.01, recover_time: float = 0.03,
                 accel_window: float = 0.03, first_build: bool = True,
                 reapply: float = 0.9, step_fraction: float = 0.02,
                 model_actuator: bool = True, slip_lock: float = 0.4, rerelease: bool = True,
                 fault_handling: FaultHandler | bool = True) -> None:
        for name, value in (("a_minus", a_minus), ("a_plus", a_plus), ("A_plus", A_plus),
                            ("build_rate", build_rate), ("release_rate", release_rate),
                            ("step", step), ("step_period", step_period),
                            ("recover_time", recover_time), ("accel_window", accel_window)):
            if not value > 0:
                raise ValueError(f"{name}={value!r} must be > 0")
        if not a_plus < A_plus:
            raise ValueError(f"a_plus={a_plus!r} must be below A_plus={A_plus!r}")
        if not 0 < slip_release < 1:
            raise ValueError(f"slip_release={slip_release!r} must be in (0, 1)")
        if not slip_release < slip_lock <= 1:
            raise ValueError(f"slip_lock={slip_lock!r} must be above slip_release "
                             f"({slip_release!r}) and at most 1")
        if not 0 <= reapply < 1:
            raise ValueError(f"reapply={reapply!r} must be in [0, 1)")
        if not 0 <= step_fraction < 1:
            raise ValueError(f"step_fraction={step_fraction!r} must be in [0, 1)")
        self.a_minus, self.a_plus, self.A_plus = float(a_minus), float(a_plus), float(A_plus)
        self.slip_release = float(slip_release)
        self.build_rate, self.release_rate = float(build_rate), float(release_rate)
        self.step_size, self.step_period = float(step), float(step_period)
        self.recover_time = float(recover_time)
        self.accel_window = float(accel_window)
        self.first_build = bool(first_build)
        self.reapply = float(reapply)
        self.step_fraction = float(step_fraction)
        self.model_actuator = bool(model_actuator)
        self.slip_lock = float(slip_lock)
        self.rerelease = bool(rerelease)
        self._handle(fault_handling)

    def describe(self) -> str:
        """The settings in one line."""
        step = (f"{self.step_fraction:g} of it" if self.step_fraction > 0
                else f"{self.step_size:g} N m")
        return (f"a = {self.a_minus:g} m/s^2, +a = {self.a_plus:g}, +A = {self.A_plus:g}, "
                f"release slip {self.slip_release:g}, slip_lock {self.slip_lock:g}, "
                f"re-apply {self.reapply:g} of the torque at the last release, steps of "
                f"{step} every {self.step_period * 1e3:g} ms"
                + (", first build" if self.first_build else "")
                + (", holds the brake's torque" if self.model_actuator else "")
                + (", re-release from the hold" if self.rerelease else ""))

    def reset(self, context: ControlContext) -> None:
        from ..errors import InputError
        if context.brakes == "all" and not context.body_speed:
            raise InputError("the rule-based ABS with all brakes needs a body-speed sensor "
                             "(no reference-speed estimate from braked wheels yet)")
        self._start(context)
        self._front = PhaseLogic(self, context.dt, context.u_max)
        self._rear = (PhaseLogic(self, context.dt, context.u_max)
                      if context.brakes == "all" else None)
        if self.model_actuator:
            from ..vehicle.actuator import parse_actuator
            for logic in (self._front, self._rear):
                if logic is not None:
                    logic.brake = copy.deepcopy(parse_actuator(context.actuator))
                    logic.brake.reset(context.dt, context.u_max)

    def _step(self, measurement: Measurement):
        sc, v = self._sc, self._ctx.vehicle
        sc.update(measurement.y, measurement.u_prev)
        front = self._front
        front.sent(measurement.u_prev, measurement.k == 0)
        a_w = v.R * front.wheel_acceleration(float(measurement.y[1]))   # [m/s^2]
        slip = -sc.kappa                        # braking slip, positive [-]
        u = front.update(a_w, slip, sc.U)
        self._diag = {"phase": float(front.phase), "wheel_accel": a_w, "slip": slip,
                      "phase_rear": 0.0, "slip_rear": 0.0}
        rear = self._rear
        if rear is None:
            return u
        rear.sent(measurement.u_prev_rear, measurement.k == 0)
        wr = float(measurement.y[2])
        slip_r = (1.0 - wr * v.R / sc.U if math.isfinite(wr) and sc.U > 0.0 else 0.0)
        u_r = rear.update(v.R * rear.wheel_acceleration(wr), slip_r, sc.U)
        self._diag.update(phase_rear=float(rear.phase), slip_rear=slip_r)
        return u, u_r
