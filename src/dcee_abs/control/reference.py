"""Reference controllers: the oracle (what the plant allows) and no ABS at all."""

from __future__ import annotations

import math
from typing import ClassVar

from .base import ControlContext, Measurement
from .slip_law import C_SLIP, slip_tracking_torque


class OracleController:
    """Knows the true state and surface and holds the true optimal slip.

    It tracks the optimal slip of the surface under the front axle (at the
    front tyre's load, for a ``.tir`` tyre whose peak moves with it) with the
    feedback-linearising law of :mod:`~dcee_abs.control.slip_law`, fed with the
    true slip, speed, acceleration and tyre force.  It tells what this plant
    allows any ABS to reach; it is not a fair competitor.

    With all four brakes (``ControlContext.brakes == "all"``) it holds each axle
    at the optimal slip of the surface under it, at that axle's load, with its
    own truth: ``(front, rear)`` torques.

    A dither (a sine on the slip reference, toward higher slip and back) can be
    added to excite the tyre for estimator studies; it costs braking.

    Parameters
    ----------
    c : float
        Slip convergence rate [1/s] (default 500, as the baselines).
    dither : float
        Amplitude of the slip dither [-] (default 0: none).
    dither_hz : float
        Its frequency [Hz].
    """

    name: ClassVar[str] = "oracle"
    needs_truth: ClassVar[bool] = True
    diagnostic_fields: ClassVar[tuple[str, ...]] = ("kappa_ref",)

    def __init__(self, c: float = C_SLIP, dither: float = 0.0, dither_hz: float = 10.0) -> None:
        if not c > 0:
            raise ValueError(f"slip gain c={c!r} must be > 0")
        if not 0 <= dither < 0.5 or not dither_hz > 0:
            raise ValueError(f"dither {dither!r} must be in [0, 0.5) and dither_hz > 0")
        self.c = c
        self.dither = dither
        self.dither_hz = dither_hz
        self._diag = {"kappa_ref": 0.0}
        self._ctx: ControlContext | None = None

    @property
    def diagnostics(self):
        return self._diag

    def reset(self, context: ControlContext) -> None:
        self._ctx = context
        self._diag = {"kappa_ref": 0.0}

    def step(self, measurement: Measurement):
        truth = measurement.truth
        if truth is None:
            raise RuntimeError("the oracle needs the truth: run it through simulate()")
        kappa_ref = truth.surface_front.optimal_slip_at(truth.Fz_front)   # at this load
        dither = (self.dither * math.sin(2 * math.pi * self.dither_hz * measurement.t)
                  if self.dither else 0.0)
        kappa_ref -= dither
        self._diag = {"kappa_ref": kappa_ref}
        front = slip_tracking_torque(truth.kappa_front, kappa_ref, truth.V_front,
                                     truth.dV_front, truth.Fx_front, self._ctx.vehicle, self.c)
        if self._ctx.brakes != "all":
            return front
        # The rear patch's speed changes as the front's (the pitch terms are small).
        rear_ref = truth.surface_rear.optimal_slip_at(truth.Fz_rear) - dither
        rear = slip_tracking_torque(truth.kappa_rear, rear_ref, truth.V_rear, truth.dV_front,
                                    truth.Fx_rear, self._ctx.vehicle, self.c)
        return front, rear


class FullBrakeController:
    """No ABS: the largest brake torque from the first step (on every braked wheel);
    the wheels lock."""

    name: ClassVar[str] = "none"
    needs_truth: ClassVar[bool] = False
    diagnostic_fields: ClassVar[tuple[str, ...]] = ()

    def __init__(self) -> None:
        self._u = 0.0

    @property
    def diagnostics(self):
        return {}

    def reset(self, context: ControlContext) -> None:
        self._u = context.u_max if context.brakes != "all" else (context.u_max, context.u_max)

    def step(self, measurement: Measurement):
        return self._u
