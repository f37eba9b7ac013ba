"""Brake actuators (SPEC 12): the torque a wheel gets for the torque asked of it.

The plant holds one brake torque over each control period ``dt``.  An actuator
sits between the controller's command and the plant (data flows one way:
controller, actuator, plant) and says which torque that is:

* :class:`IdealBrake` (the paper's, the default): the command, at once.
* :class:`HydraulicBrake`: a dead time ``dead``, then a first-order lag with
  time constant ``tau``, whose rate of change is limited to ``rate``.  With the
  command ``c`` held over each period, the lag's state at the period's end is
  exactly ``x + (y - x) exp(-dt / tau)`` (``x`` the delayed command, ``y`` the
  state at its start), then limited to ``y +- rate dt``; the plant gets the
  mean of the state over the period (the trapezoid of its two ends).  A dead
  time that is not a whole number of periods is the period mean of the
  delayed, held command: a blend of the two commands it straddles.
  The preset (SPEC 12): ``tau`` 10 ms (MathWorks ``sldemo_absbrake``), dead
  time 2 ms, full scale in 0.1 s (30 000 N m/s for 3000 N m).

Text form (command line and campaigns, :func:`parse_actuator`): ``ideal``,
``hydraulic`` or ``hydraulic:tau=0.01,dead=0.002,rate=30000`` (any subset).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from . import _kernels as kernels

from ..errors import InputError


@dataclass
class IdealBrake:
    """Torque as commanded, at once (the paper's actuator)."""

    name = "ideal"

    def reset(self, dt: float, u_max: float) -> None:
        """Start a run with control period ``dt`` [s] and torque limit ``u_max`` [N m]."""
        self.torque = 0.0

    def apply(self, command: float) -> float:
        """The torque [N m] held over this period for ``command`` [N m]."""
        self.torque = float(command)
        return self.torque

    def preview(self, command, periods: int = 1):
        """The torque [N m] ``command`` (a float, or an array of candidates) [N m],
        held from now, gives in the ``periods``-th period; the brake's state is left
        as it is.  The command itself (an array: a copy)."""
        c = np.array(command, dtype=float)
        return float(c) if c.ndim == 0 else c

    def describe(self) -> str:
        return "ideal"


@dataclass
class HydraulicBrake:
    """A hydraulic brake: dead time, first-order lag, rate limit (module doc).

    Parameters
    ----------
    tau : float
        Time constant of the lag [s] (> 0).
    dead : float
        Dead time [s] (>= 0).
    rate : float
        Largest rate of change of the torque [N m/s] (> 0; ``inf``: none).
    """

    tau: float = 0.01
    dead: float = 0.002
    rate: float = 30000.0
    torque: float = field(default=0.0, init=False)

    name = "hydraulic"

    def __post_init__(self):
        for key, value, ok in (("tau", self.tau, lambda v: v > 0 and math.isfinite(v)),
                               ("dead", self.dead, lambda v: 0 <= v < 10 and math.isfinite(v)),
                               ("rate", self.rate, lambda v: v > 0)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not ok(value):
                raise InputError(f"hydraulic brake: {key}={value!r} must be "
                                 + {"tau": "a time constant > 0 s",
                                    "dead": "a dead time from 0 to 10 s",
                                    "rate": "a rate > 0 N m/s"}[key])

    def reset(self, dt: float, u_max: float) -> None:
        """Start a run with control period ``dt`` [s] and torque limit ``u_max`` [N m]."""
        self.dt = float(dt)
        periods = self.dead / self.dt
        whole = math.floor(periods + 1e-9)
        self._fraction = periods - whole if periods - whole > 1e-9 else 0.0
        self._queue = deque([0.0] * (whole + 1), maxlen=whole + 2)
        self._decay = math.exp(-self.dt / self.tau)
        self._step = self.rate * self.dt
        self.torque = 0.0

    def apply(self, command: float) -> float:
        """The mean torque [N m] over this period for ``command`` [N m] (module doc)."""
        q = self._queue
        q.append(float(command))
        # (q holds the commands k - n - 1 ... k, n whole periods of dead time)
        mean, self.torque = self._lag(self._delayed(q[1], q[0]), self.torque)
        return mean

    def preview(self, command, periods: int = 1):
        """The mean torque [N m] that ``command`` (a float, or an array of candidates)
        [N m], held from now, gives in the ``periods``-th period; the brake's state is
        left as it is.

        The periods before the command reaches the lag (its dead time) are the same
        for every candidate and are stepped once; an array of candidates is stepped
        together from there (a float or an array, as ``command``)."""
        c = np.array(command, dtype=float)
        # After k + 1 periods the queue is the commands held followed by k + 1 new
        # ones, of which it keeps the last ``maxlen``: its entry j is held[i + j], or
        # the new command once that index passes the held ones.
        held = list(self._queue)
        n, keep = len(held), self._queue.maxlen
        y, mean = self.torque, 0.0
        for k in range(periods):
            i = max(n + k + 1 - keep, 0)                # held index of the queue's first entry
            if i + 1 >= n:                   # the new command reaches the lag from here
                break
            mean, y = self._lag(self._delayed(held[i + 1], held[i]), y)   # (one float)
        else:
            return float(mean) if c.ndim == 0 else np.full(c.shape, mean)
        # the candidates, each held to the end (compiled, through the same lag_period)
        flat = np.ascontiguousarray(c.reshape(-1))
        out = np.empty_like(flat)
        kernels.hydraulic_preview(flat, float(y), float(held[i]) if i < n else 0.0, i < n,
                                  periods - k, self._fraction, self._decay, self._step, out)
        return float(out[0]) if c.ndim == 0 else out.reshape(c.shape)

    def _delayed(self, newer: float, older: float) -> float:
        """The command the lag sees over a period [N m] (``kernels.delayed_command``)."""
        return kernels.delayed_command(newer, older, self._fraction)

    def _lag(self, x: float, y: float) -> tuple[float, float]:
        """``(mean torque over the period, lag state at its end)`` [N m] of one period
        from the lag state ``y`` with the delayed command ``x`` (``kernels.lag_period``)."""
        return kernels.lag_period(x, y, self._decay, self._step)

    def describe(self) -> str:
        return f"hydraulic:tau={self.tau:g},dead={self.dead:g},rate={self.rate:g}"


#: Actuators by name, with their default settings.
ACTUATORS = {"ideal": IdealBrake, "hydraulic": HydraulicBrake}


def parse_actuator(text) -> IdealBrake | HydraulicBrake:
    """An actuator from its text form (module doc), or ``InputError`` naming what is wrong."""
    if isinstance(text, (IdealBrake, HydraulicBrake)):
        return text
    if not isinstance(text, str) or not text.strip():
        raise InputError(f"actuator {text!r}: give ideal or hydraulic[:tau=S,dead=S,rate=NM_PER_S]")
    name, _, rest = text.strip().partition(":")
    if name not in ACTUATORS:
        raise InputError(f"unknown actuator {name!r}: choose from {', '.join(ACTUATORS)}")
    if name == "ideal":
        if rest:
            raise InputError(f"actuator {text!r}: ideal takes no settings")
        return IdealBrake()
    settings = {}
    for item in filter(None, (part.strip() for part in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq or key not in ("tau", "dead", "rate"):
            raise InputError(f"actuator {text!r}: {item!r} is not tau=, dead= or rate=")
        try:
            settings[key] = float(value)
        except ValueError:
            raise InputError(f"actuator {text!r}: {key}={value!r} is not a number") from None
    return HydraulicBrake(**settings)
