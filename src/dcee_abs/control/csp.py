"""CSP: continuous sinusoidal-perturbation extremum seeking (Ariyur & Krstic 2003).

The baseline of Section V-C.  It seeks the braking slip ``lam = -kappa`` that
maximises the front friction ``mu`` (estimated by :class:`SpeedConditioner` from
the low-pass filtered speeds, 20 Hz on U and 100 Hz on omega), and holds it with
the feedback-linearising slip law of gain ``c = 500``.

The loop, each period::

    J       = mu_hat
    J_hp    = J - LPF_{f_hp}(J)                        (high-pass: remove the mean)
    lam_hat += dt * k * J_hp * sin(w t - phi)          (demodulate, integrate)
    kappa_ref = -(lam_hat + a sin(w t))                (perturb)
    u = slip_tracking_torque(kappa_hat, kappa_ref, ...)

Settings (public ESC-ABS practice: a perturbation well below the slip loop's
bandwidth, 500 rad/s here, and above the body's pitch mode, 1 Hz; an
amplitude of one or two hundredths of slip; a high-pass corner a few times
below the perturbation; demodulation shifted by the phase lag ``phi`` of the
slip loop and the estimate's filters at the perturbation frequency, 49 degrees
here, without which the gradient's sign is lost near 90 degrees of lag):
``a = 0.02``, ``f = 5 Hz``, ``f_hp = 2 Hz``, integrator
gain ``k = 5`` (the estimate moves ``k a/2 dmu/dlam`` per second, 0.1/s at a
slope of 2; on dry, 2 seeds, k = 5 gave ratios 1.087-1.091 against 1.11-1.12 at
k = 2 and, with a 1 Hz high-pass, 1.13-1.17), ``lam_hat`` starts at 0.1 and is kept in ``[0.02, 0.4]``; the
adaptation starts after 0.1 s, once the friction no longer rises with the onset
of braking (the high-pass would read that rise as a gradient).
"""

from __future__ import annotations

import math
from typing import ClassVar

from .base import ControlContext, Measurement
from .fault_handling import FaultHandler, HandledSteps
from .signals import LowPassFilter
from .slip_law import C_SLIP, slip_tracking_torque


class CSPController(HandledSteps):
    """Sinusoidal-perturbation extremum seeking of the optimal slip.

    Parameters
    ----------
    amplitude : float
        Perturbation amplitude on braking slip [-].
    frequency_hz : float
        Perturbation frequency [Hz].
    highpass_hz : float
        High-pass corner on the measured friction [Hz].
    gain : float
        Integrator gain [1/s per unit of demodulated friction].
    lam0 : float
        Initial slip estimate [-].
    c : float
        Slip-tracking gain [1/s] (paper: 500).
    start_after : float
        Adaptation starts after this time [s], so that the rise of the friction
        at the onset of braking is not read as a gradient.
    fault_handling : FaultHandler or bool
        Sensor checks and the braking fallback between the sensors and this
        controller (:class:`~dcee_abs.control.fault_handling.FaultHandler`; True,
        the default: its defaults; False: the paper's controller alone).  On
        clean sensors it changes nothing.
    """

    name: ClassVar[str] = "csp"
    needs_truth: ClassVar[bool] = False
    diagnostic_fields: ClassVar[tuple[str, ...]] = ("kappa_ref", "lam_hat", "mu_hat", "kappa_hat",
                                                    *FaultHandler.fields)

    def __init__(self, amplitude: float = 0.02, frequency_hz: float = 5.0,
                 highpass_hz: float = 2.0, gain: float = 5.0, lam0: float = 0.1,
                 c: float = C_SLIP, start_after: float = 0.1,
                 fault_handling: FaultHandler | bool = True) -> None:
        for name, value in (("amplitude", amplitude), ("frequency_hz", frequency_hz),
                            ("highpass_hz", highpass_hz), ("gain", gain), ("c", c)):
            if not value > 0:
                raise ValueError(f"{name}={value!r} must be > 0")
        if not 0 < lam0 < 1:
            raise ValueError(f"lam0={lam0!r} must be in (0, 1)")
        self.amplitude, self.frequency_hz, self.highpass_hz = amplitude, frequency_hz, highpass_hz
        self.gain, self.lam0, self.c, self.start_after = gain, lam0, c, start_after
        self._handle(fault_handling)

    def reset(self, context: ControlContext) -> None:
        self._start(context)
        self._mean = LowPassFilter(self.highpass_hz, context.dt)
        self._lam = self.lam0
        # Phase lag from the slip reference to the friction estimate at the perturbation
        # frequency: the slip loop and the three first-order filters in the estimate.
        f = self.frequency_hz
        sc = self._sc
        self._phase = (math.atan(2 * math.pi * f / self.c)
                       + sum(math.atan(f / lp.cutoff_hz) for lp in (sc.lp_wf, sc.lp_dwf, sc.lp_mu)))

    def _step(self, measurement: Measurement) -> float:
        sc = self._sc
        sc.update(measurement.y, measurement.u_prev)
        t = measurement.t
        w = 2.0 * math.pi * self.frequency_hz
        s = math.sin(w * t)
        J = sc.mu
        J_hp = J - self._mean.filter(J)
        if t >= self.start_after:       # demodulate with the lag compensated
            demod = J_hp * math.sin(w * t - self._phase)
            self._lam = min(max(self._lam + self._ctx.dt * self.gain * demod, 0.02), 0.4)
        kappa_ref = -(self._lam + self.amplitude * s)
        self._diag = {"kappa_ref": kappa_ref, "lam_hat": self._lam, "mu_hat": J,
                      "kappa_hat": sc.kappa}
        return slip_tracking_torque(sc.kappa, kappa_ref, sc.U, -sc.decel, sc.Fx,
                                    self._ctx.vehicle, self.c)
