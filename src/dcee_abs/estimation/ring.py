"""Each particle's recent wheel speeds, to predict a toothed ring's reading.

A toothed ring (:class:`~dcee_abs.sensors.ToothedWheelSensors`) does not read
the wheel's speed now: it reads one tooth over the time between its last two
edges, the wheel's *mean* speed over that interval, and holds it until the next
edge.  A particle filter can predict exactly that from each particle's own past:
:class:`RingHistory` keeps every particle's front and rear wheel speeds at the
last ``K`` period ends (resampled with the particles) and gives each particle's
mean over a reading's window (:func:`~dcee_abs.estimation._kernels.interval_means`).
A reading that is only a bound (the next edge overdue: the wheel turned less than a
tooth since the last one) is predicted as the larger of the particle's mean and the
reading, so that only particles faster than the bound are penalised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _kernels as kernels


@dataclass(frozen=True)
class RingWindow:
    """Where a ring's reading was true, as seen now.

    Attributes
    ----------
    end_age : float
        Time since the end of the tooth interval the reading averages [s].
    length : float
        The interval's length, one tooth over the reading [s].
    bound : bool
        The reading is an upper bound (the next edge is overdue), not a mean.
    """

    end_age: float
    length: float
    bound: bool = False


class RingHistory:
    """Every particle's front and rear wheel speeds over the last ``periods`` periods.

    Parameters
    ----------
    dt : float
        Control period [s].
    periods : int
        Periods kept [-]: 64 at 1 ms covers a 48-tooth ring's interval down to
        2 rad/s of wheel speed (0.6 m/s); a longer window is cut there.
    """

    def __init__(self, dt: float, periods: int = 64) -> None:
        if not dt > 0 or isinstance(periods, bool) or int(periods) != periods or periods < 2:
            raise ValueError(f"dt {dt!r} s > 0 and periods {periods!r} >= 2 (an integer) needed")
        self.dt, self.periods = float(dt), int(periods)
        self._h: np.ndarray | None = None
        self._head = 0

    def reset(self, values: np.ndarray) -> None:
        """Start from particles ``values`` ``(n, 7)`` that have rolled at their speeds."""
        self._h = np.ascontiguousarray(
            np.repeat(values[:, None, 1:3], self.periods, axis=1), dtype=float)
        self._head = 0

    def push(self, values: np.ndarray) -> None:
        """Record this period's predicted wheel speeds (columns 1 and 2 of ``values``)."""
        self._head = (self._head + 1) % self.periods
        self._h[:, self._head, :] = values[:, 1:3]

    def take(self, idx: np.ndarray) -> None:
        """Keep the histories of the resampled particles ``idx``."""
        self._h = np.ascontiguousarray(self._h[idx])

    def shift(self, delta: np.ndarray) -> None:
        """Move each particle's past by ``delta`` ``(n, 2)`` [rad/s], as a move step
        moved its wheel speeds now (the regularisation jitters states, not pasts)."""
        self._h += delta[:, None, :]

    def observed(self, values: np.ndarray, y: np.ndarray, windows) -> np.ndarray:
        """What each particle predicts the sensors read: ``(n, 3)``, the states
        ``[U, omega_f, omega_r]`` with each wheel that has a window (``windows[1]``,
        ``windows[2]``: :class:`RingWindow` or None) replaced by its mean over it."""
        obs = np.array(values[:, :3], dtype=float)
        for j in (1, 2):
            w = windows[j]
            if w is None or not np.isfinite(y[j]):
                continue
            out = np.empty(len(obs))
            kernels.interval_means(self._h, self._head, j - 1, w.end_age / self.dt,
                                   w.length / self.dt, out)
            obs[:, j] = np.maximum(out, y[j]) if w.bound else out
        return obs


__all__ = ["RingHistory", "RingWindow"]
