"""Bisection extremum seeking of the optimal slip (after Xu et al. 2020).

The source is not public; this is our reconstruction of what Section V-C says
(bracket ``[a, b] = [0.1, 0.2]`` on braking slip, tolerance ``l_d = 0.001``,
a "reachability" slip controller), written down so that it can be judged.

Search, on braking slip ``lam = -kappa``:

1. ``m = (a + b) / 2``; probe ``m - delta`` and ``m + delta`` (``delta = 0.02``),
   the order alternating between iterations.  Closer probes (0.005 was tried)
   differ in friction by less than the estimate's noise and drift over a probe,
   and the comparisons become coin flips (on wet it settled at 0.166 for a peak
   at 0.104).
2. For each probe: track it until the slip (its 20 Hz smoothed estimate: the raw
   one is noisy to +-0.008) has been within ``reach_tol`` (0.01) of it for
   ``settle`` (10 ms): the reachability condition; then average the friction
   estimate over ``average`` (40 ms).
3. If the friction is higher at ``m + delta`` the peak is to the right: ``a = m``;
   otherwise ``b = m``.
4. When ``b - a < l_d``, hold ``lam* = (a + b) / 2``.  While holding, if the
   friction estimate (through a further 2 Hz filter: on snow the raw estimate is
   noisy to +-20 %) leaves a band of +-20 % around its value at convergence
   (the mean of the last two probes), the road has changed: the bracket is reset
   to ``[0.1, 0.2]`` and the search starts again.  (The body's pitch alone moves
   the estimate by 5-8 %, noise adds a few percent; dry to wet is -38 %.)  Below
   3 m/s no restart is made.

Measured (seed 0, 20 m/s): it converges without restarts on dry, wet and snow, to
0.164 on dry (peak 0.15), 0.150 on wet (peak 0.104) and 0.150 on snow (peak
0.18): near the top of a flat peak the two probes differ by less than what the
body's pitch does to the estimate during a probe, so the comparisons carry a
bias.  A road change during the search (dry to wet at 0.5 s) is not detected:
the restart test runs only while holding.

When the optimum lies outside the bracket, every comparison points the same
way and the search converges to the nearer end (0.1 or 0.2) and holds it: on a
surface whose peak is at 0.25 it brakes at 0.2.  The three presets (0.104, 0.15,
0.18) lie inside.

Reachability slip controller: the feedback-linearising law of
:mod:`~dcee_abs.control.slip_law` plus a saturated reaching term, so that the
slip error obeys ``ds/dt = -c s - eta sat(s / phi)`` with ``c = 500``,
``eta = 5 /s`` and ``phi = 0.01``: it reaches the probe in finite time from any
error and then behaves like the linear law.
"""

from __future__ import annotations

from typing import ClassVar

from ..road.tyre import U_FLOOR
from .base import ControlContext, Measurement
from .fault_handling import FaultHandler, HandledSteps
from .signals import LowPassFilter
from .slip_law import C_SLIP, slip_tracking_torque


#: Below this speed [m/s] the friction estimate is too noisy to detect a road change.
RESTART_MIN_SPEED = 3.0


class BisectionController(HandledSteps):
    """Bracketing search of the optimal slip with a reachability slip controller.

    Parameters
    ----------
    bracket : tuple (a, b)
        Initial bracket on braking slip [-] (paper: 0.1, 0.2).
    tolerance : float
        Stop when the bracket is narrower [-] (paper: 0.001).
    delta : float
        Half-spacing of the two probes around the midpoint [-].
    reach_tol : float
        Slip error that counts as reached [-].
    settle, average : float
        Time inside ``reach_tol`` before measuring, and averaging time [s].
    restart_band : float
        Relative change of the friction estimate that restarts the search [-].
    c, eta, phi : float
        Slip controller: linear gain [1/s], reaching rate [1/s], boundary layer [-].
    fault_handling : FaultHandler or bool
        Sensor checks and the braking fallback between the sensors and this
        controller (:class:`~dcee_abs.control.fault_handling.FaultHandler`; True,
        the default: its defaults; False: the paper's controller alone).  On
        clean sensors it changes nothing.
    """

    name: ClassVar[str] = "bisection"
    needs_truth: ClassVar[bool] = False
    diagnostic_fields: ClassVar[tuple[str, ...]] = ("kappa_ref", "a", "b", "mu_hat", "kappa_hat",
                                                    "restarts", *FaultHandler.fields)

    def __init__(self, bracket=(0.1, 0.2), tolerance: float = 0.001, delta: float = 0.02,
                 reach_tol: float = 0.01, settle: float = 0.010, average: float = 0.040,
                 restart_band: float = 0.20, c: float = C_SLIP, eta: float = 5.0,
                 phi: float = 0.01, fault_handling: FaultHandler | bool = True) -> None:
        a, b = (float(x) for x in bracket)
        if not 0 < a < b < 1:
            raise ValueError(f"bracket {bracket!r} must satisfy 0 < a < b < 1")
        if not (0 < tolerance < b - a and 0 < delta <= (b - a) / 2):
            raise ValueError(f"tolerance {tolerance!r} and delta {delta!r} do not fit the bracket")
        self.bracket, self.tolerance, self.delta = (a, b), tolerance, delta
        self.reach_tol, self.settle, self.average = reach_tol, settle, average
        self.restart_band, self.c, self.eta, self.phi = restart_band, c, eta, phi
        self._handle(fault_handling)

    def reset(self, context: ControlContext) -> None:
        self._start(context)
        self._slow = LowPassFilter(2.0, context.dt)
        self._restarts = 0
        self._start_search()

    def _start_search(self) -> None:
        self._a, self._b = self.bracket
        self._iteration = 0
        self._probes: list[float] = []          # friction at the two probes, in probe order
        self._new_probe()
        self._hold_mu: float | None = None
        self._last_mu = 0.0

    def _new_probe(self) -> None:
        # The order of the two probes alternates between iterations, so that a slow
        # drift of the friction estimate (the body's pitch) does not bias every
        # comparison the same way.
        m = 0.5 * (self._a + self._b)
        first = -self.delta if self._iteration % 2 == 0 else self.delta
        self._target = m + (first if not self._probes else -first)
        self._inside = 0.0
        self._acc, self._n = 0.0, 0

    def _searching(self) -> bool:
        return self._b - self._a >= self.tolerance

    def _step(self, measurement: Measurement) -> float:
        sc = self._sc
        sc.update(measurement.y, measurement.u_prev)
        dt = self._ctx.dt
        lam = -sc.kappa_smooth
        if self._searching():
            self._inside = self._inside + dt if abs(lam - self._target) < self.reach_tol else 0.0
            if self._inside >= self.settle:            # reached: measure
                self._acc += sc.mu
                self._n += 1
                if self._n * dt >= self.average:
                    self._probes.append(self._acc / self._n)
                    if len(self._probes) == 2:
                        self._last_mu = 0.5 * (self._probes[0] + self._probes[1])
                        m = 0.5 * (self._a + self._b)
                        low, high = (self._probes if self._iteration % 2 == 0
                                     else self._probes[::-1])
                        self._iteration += 1
                        if high > low:
                            self._a = m
                        else:
                            self._b = m
                        self._probes = []
                    if self._searching():
                        self._new_probe()
                    else:
                        self._target = 0.5 * (self._a + self._b)
        elif sc.U > RESTART_MIN_SPEED:
            mu_slow = self._slow.filter(sc.mu)
            if self._hold_mu is None:
                self._hold_mu = self._last_mu
                self._slow.reset(self._last_mu)
            elif abs(mu_slow - self._hold_mu) > self.restart_band * self._hold_mu:
                self._restarts += 1
                self._start_search()
        kappa_ref = -self._target
        self._diag = {"kappa_ref": kappa_ref, "a": self._a, "b": self._b, "mu_hat": sc.mu,
                      "kappa_hat": sc.kappa, "restarts": float(self._restarts)}
        return self._torque(sc, kappa_ref)

    def _torque(self, sc, kappa_ref: float) -> float:
        """Linear law plus a saturated reaching term (the reachability controller)."""
        v = self._ctx.vehicle
        s = sc.kappa - kappa_ref
        sat = max(-1.0, min(1.0, s / self.phi))
        u = slip_tracking_torque(sc.kappa, kappa_ref, sc.U, -sc.decel, sc.Fx, v, self.c)
        return u + v.I_w / v.R * max(sc.U, U_FLOOR) * self.eta * sat
