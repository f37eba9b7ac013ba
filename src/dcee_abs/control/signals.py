"""Signal conditioning for the extremum-seeking baselines (Section V-C).

* :class:`LowPassFilter`: first-order discrete low-pass, exact for a constant
  input over each period (``alpha = 1 - exp(-2 pi f_c dt)``).
* :class:`SpeedConditioner`: the paper's filters on the measured speeds (20 Hz on
  U, 100 Hz on omega), a filtered derivative of the front wheel speed, and from
  them the slip, the front tyre force and the friction coefficient the baselines
  seek to maximise.

Friction estimate.  Both baselines need ``mu`` at the front tyres.  Differentiating
the body speed is hopeless at this noise (0.45 m/s at 1 kHz gives decelerations
good to about 2 m/s^2 after a 10 Hz filter), but the wheel equation (6) gives the
tyre force from the known brake torque and the small wheel inertia:
``R F_x = -u - I_w domega/dt``; the ``I_w domega/dt`` term is only a few N m.
The normal load is the quasi-static one with the measured force (front-only
braking, ``F_X = 2 F_x``; ``vehicle._kernels.quasi_static_tyre_loads``):
``F_z = (m g (x_G - b) - 2 F_x h) / (2 L)`` per front tyre.  An ABS ECU knows its
brake torque, so this is fair to the baselines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..estimation.ring import RingWindow
from ..road._kernels import slip
from ..road.tyre import U_FLOOR
from ..vehicle._kernels import quasi_static_tyre_loads
from ..vehicle.params import VehicleParams


@dataclass
class LowPassFilter:
    """``y_k = y_{k-1} + alpha (x_k - y_{k-1})``, ``alpha = 1 - exp(-2 pi f_c dt)``.

    Parameters
    ----------
    cutoff_hz : float
        Corner frequency [Hz].
    dt : float
        Sample period [s].
    """

    cutoff_hz: float
    dt: float
    value: float | None = field(default=None, init=False)

    def __post_init__(self):
        if not (self.cutoff_hz > 0 and self.dt > 0):
            raise ValueError(f"cutoff {self.cutoff_hz!r} Hz and dt {self.dt!r} s must be > 0")
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * self.dt)

    def reset(self, value: float | None = None) -> None:
        self.value = value

    def filter(self, x: float) -> float:
        """Take one sample, return the filtered value (the first sample passes through)."""
        if self.value is None or not math.isfinite(self.value):
            self.value = x
        elif math.isfinite(x):
            self.value += self.alpha * (x - self.value)
        return self.value


class SpeedConditioner:
    """Filtered speeds, slip, front tyre force and friction from noisy measurements.

    Parameters
    ----------
    vehicle : VehicleParams
    dt : float
        Control period [s].
    f_U, f_omega : float
        Low-pass corners on U and on the wheel speeds [Hz] (paper: 20, 100).
    f_derivative : float
        Corner of the filter on the wheel acceleration [Hz].
    f_mu : float
        Corner of the filter on the friction estimate [Hz].

    Attributes
    ----------
    U, omega_f : float
        Filtered speeds [m/s], [rad/s].
    kappa : float
        Slip from the filtered speeds [-].
    kappa_smooth : float
        The same through a further 20 Hz filter, for decisions on it [-].
    mu : float
        Filtered friction estimate of the front tyres [-].
    Fx : float
        Front tyre force from ``mu`` and the quasi-static load [N] (negative braking).
    """

    def __init__(self, vehicle: VehicleParams, dt: float, f_U: float = 20.0,
                 f_omega: float = 100.0, f_derivative: float = 20.0,
                 f_mu: float = 10.0) -> None:
        self.vehicle = vehicle
        self.dt = dt
        self.lp_U = LowPassFilter(f_U, dt)
        self.lp_wf = LowPassFilter(f_omega, dt)
        self.lp_dwf = LowPassFilter(f_derivative, dt)
        self.lp_mu = LowPassFilter(f_mu, dt)
        self.lp_kappa = LowPassFilter(20.0, dt)
        self.kappa_smooth = 0.0
        self._wf_prev: float | None = None
        self._since = 0.0
        self.U = self.omega_f = self.domega_f = self.kappa = self.Fx = self.mu = 0.0

    def update(self, y, u_prev: float) -> None:
        """Take the measurement ``y = [U, omega_f, omega_r]`` and the torque applied since
        the last one ``u_prev`` [N m]; refresh every estimate."""
        v = self.vehicle
        U_in = float(y[0])
        if not math.isfinite(U_in):      # no body speed: the free-rolling rear wheel's (SPEC 12)
            U_in = float(y[2]) * v.R
        self.U = self.lp_U.filter(U_in)  # (a missing sample holds the filter)
        self._since += self.dt
        if math.isfinite(float(y[1])):
            wf = self.lp_wf.filter(float(y[1]))
            if self._wf_prev is not None:  # over the time since the last wheel sample
                self.domega_f = self.lp_dwf.filter((wf - self._wf_prev) / self._since)
            self._wf_prev, self._since = wf, 0.0
        elif self.lp_wf.value is not None and math.isfinite(self.lp_wf.value):
            wf = self.lp_wf.value
        else:                            # no wheel reading yet: the car starts rolling freely
            wf = self.U / v.R
        self.omega_f = wf
        # Eq. (9); before any speed is read (toothed rings and no body-speed sensor, in
        # the first periods) the car rolls freely as it starts.
        self.kappa = slip(wf, self.U, v.R, U_FLOOR) if math.isfinite(wf + self.U) else 0.0
        self.kappa_smooth = self.lp_kappa.filter(self.kappa)
        # Eq. (6): R F_x = T - I_w domega/dt with T = -u (brake) on the front wheel.
        Fx_raw = (-u_prev - v.I_w * self.domega_f) / v.R
        self.mu = self.lp_mu.filter(-Fx_raw / self._load(Fx_raw))
        # The force that goes with the smoothed mu: F = -mu F_z(F), F_z depending on F
        # through the load transfer; one fixed-point step from the raw force.
        self.Fx = -self.mu * self._load(-self.mu * self._load(Fx_raw))

    def load_at_friction(self, mu: float) -> float:
        """Quasi-static normal load of one front tyre braking at friction ``mu`` [N]
        (one fixed-point step through the load transfer, as ``Fx``)."""
        return self._load(-mu * self._load(0.0))

    def _load(self, Fx: float) -> float:
        """Quasi-static normal load of one front tyre under front force ``Fx`` [N]."""
        v = self.vehicle
        return quasi_static_tyre_loads(-2.0 * abs(Fx), v.m * v.g, v.lever_front, v.lever_rear,
                                       v.h, 0.5 / v.L)[0]

    @property
    def decel(self) -> float:
        """Deceleration of the car from the front tyre force [m/s^2] (front-only braking)."""
        return -2.0 * self.Fx / self.vehicle.m


class RingReadingVariance:
    """How sure one toothed ring's reading is: its variance [rad^2/s^2], period by period.

    A ring's reading (:class:`~dcee_abs.sensors.ToothedWheelSensors`) is exact
    but old: the wheel's mean speed over the last tooth interval
    ``T = p / speed`` (``p = 2 pi / teeth``), held until the next edge, so it
    was true between ``T / 2`` and ``3 T / 2`` (plus the period it is sampled
    in) ago, ``T + dt / 2`` on average; or, when the next edge is overdue, one
    tooth over the time since the last, which is again ``p / speed``.  Its
    error is the wheel's change over that age: its acceleration times the
    age.  The acceleration is the larger of ``alpha`` and the one the last two
    distinct readings show (a brake torque step swings a wheel at a thousand
    rad/s^2 for a few periods, when a reading 3 ms old is 3 rad/s off).  The
    variance is the data sheet's plus ``min(acceleration age, speed)^2`` (a
    wheel speed is never below 0, so a small reading of a locking wheel is
    surely small).

    Parameters
    ----------
    teeth : int
        Teeth on the ring.
    dt : float
        Control period [s].
    variance : float
        The data sheet's variance of a wheel-speed reading [rad^2/s^2].
    alpha : float
        Least wheel acceleration that sets the error of an old reading
        [rad/s^2]: 100 is this car's front wheel at about 30 m/s^2 of
        circumferential acceleration, typical of an ABS cycle.
    """

    def __init__(self, teeth: int, dt: float, variance: float, alpha: float = 100.0) -> None:
        if not (teeth >= 1 and dt > 0 and variance >= 0 and alpha >= 0):
            raise ValueError(f"teeth {teeth!r} >= 1, dt {dt!r} > 0, variance {variance!r} >= 0 "
                             f"and alpha {alpha!r} >= 0 needed")
        self.pitch = 2.0 * math.pi / teeth
        self.dt, self.sheet, self.alpha = float(dt), float(variance), float(alpha)
        self.reset()

    def reset(self) -> None:
        self._last = math.nan        # last distinct reading [rad/s]
        self._t_last = 0.0           # when it came [s]
        self._rate = 0.0             # the wheel acceleration the readings show [rad/s^2]
        self._slope = 0.0            # and its sign [rad/s^2]
        self._bound = False          # the last distinct reading is an overdue bound

    def variance(self, t: float, speed: float) -> float:
        """The variance of ``speed`` [rad/s], the reading at ``t`` [s] (NaN: NaN; 0, a
        standing wheel: the data sheet's)."""
        if not math.isfinite(speed):
            return math.nan
        if speed != self._last:
            if math.isfinite(self._last):
                self._slope = (speed - self._last) / max(t - self._t_last, self.dt)
                self._rate = abs(self._slope)
                self._bound = self._is_bound(t, speed)
            else:
                self._bound = False
            self._last, self._t_last = speed, t
        if speed <= 0.0:
            return self.sheet
        age = self.pitch / speed + 0.5 * self.dt
        spread = min(max(self.alpha, self._rate) * age, speed)
        return self.sheet + spread * spread

    def _is_bound(self, t: float, speed: float) -> bool:
        """Whether a new reading ``speed`` at ``t`` is an overdue bound, one tooth over
        the time since the last edge, rather than a mean between two edges: a
        bound's interval grows by just the time between readings (tested before
        the last reading is replaced).  The first bound after an edge cannot be
        told from an edge by its readings alone: any lower reading whose interval
        is at least the time since the last one came may be one, and is taken for
        a bound (:meth:`window` takes it for a mean once it is held into a second
        period, which a bound never is)."""
        last = self._last
        if not (speed > 0.0 and last > 0.0 and speed < last):
            return False
        grow = self.pitch / speed - self.pitch / last
        since = t - self._t_last
        if abs(grow - since) <= 1e-9:
            return True
        # (a first bound: one tooth over at least the time since the last reading came)
        return self.pitch / speed >= since - 1e-9

    def window(self, t: float, speed: float):
        """Where the reading ``speed`` [rad/s] at ``t`` [s] was true, after
        :meth:`variance` at ``t``: a :class:`~dcee_abs.estimation.ring.RingWindow`
        one tooth interval ``p / speed`` long, ending half a period before the
        reading came (its edge fell somewhere in that period), or, marked as a
        bound when the next edge is overdue, as it came; None for a missing
        reading or a standing wheel (read as it is)."""
        if not (math.isfinite(speed) and speed > 0.0):
            return None
        # (a bound changes every period: a reading held into a second one was an edge's)
        bound = self._bound and t - self._t_last < 0.5 * self.dt
        late = 0.0 if bound else 0.5 * self.dt       # (a bound's interval ends as it comes)
        return RingWindow((t - self._t_last) + late, self.pitch / speed, bound)

    def window_variance(self, t: float, speed: float) -> float:
        """The variance [rad^2/s^2] of the reading ``speed`` as the mean over its
        :meth:`window`: the data sheet's plus the error of not knowing where in its
        period each edge fell (uniform over a period: the acceleration times
        ``dt / sqrt(12)``), after :meth:`variance` at ``t``."""
        if not math.isfinite(speed):
            return math.nan
        spread = max(self.alpha, self._rate) * self.dt
        return self.sheet + spread * spread / 12.0

    def extrapolated(self, t: float, speed: float) -> float:
        """The reading ``speed`` [rad/s] at ``t`` [s] carried to now, after
        :meth:`variance` at ``t``: the reading is the wheel's mean speed over
        the last tooth interval ``p / speed``, which ended at the edge just before
        the reading came (half a period before, on average), so it was true
        ``age = t - t_came + p / (2 speed) + dt / 2`` ago; the wheel has since
        changed by about the slope of the last two distinct readings times that
        age (an ECU's extrapolation of its wheel-speed channel).  The slope is
        rough: the periods the readings came in round the time between them (2
        or 3 ms for 2.6), and a reading that is an overdue bound is taken for a
        mean; the time between the middles of the two tooth intervals, exact for
        two means, was worse in closed loop (``docs/reliability.md``).  The age is
        taken at most one tooth interval and a period (a ring's next edge is
        due by then, and a reading held longer is a fault, not an old
        reading), and the result is never below 0.  A missing reading or a
        standing wheel: the reading itself."""
        if not (math.isfinite(speed) and speed > 0.0):
            return speed
        interval = self.pitch / speed
        age = min((t - self._t_last) + 0.5 * interval + 0.5 * self.dt, interval + self.dt)
        return max(0.0, speed + self._slope * age)
