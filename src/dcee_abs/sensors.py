"""Sensors (SPEC 4): noisy body speed and axle wheel speeds every control period.

``y = [U, omega_f, omega_r] + V``, ``V ~ N(0, diag(0.2, 0.5, 0.5))`` (variances,
in m^2/s^2 and rad^2/s^2), as in Section V of the paper.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .paper import SENSOR_NOISE_VARIANCE

from .vehicle.plant import StateIndex

#: Measurement noise variances of [U, omega_f, omega_r] (the paper's values).
PAPER_NOISE_VARIANCE = SENSOR_NOISE_VARIANCE


@dataclass(frozen=True)
class SpeedSensors:
    """Additive Gaussian noise on body speed and front/rear wheel speed.

    Parameters
    ----------
    variance : tuple of 3 floats
        Noise variances of U [m^2/s^2], omega_f and omega_r [rad^2/s^2].
    body_speed : bool
        Whether the car measures its body speed (the paper's does; production
        cars do not, SPEC 12: then every U reading is missing, NaN, and U must
        come from the wheels).
    """

    variance: tuple[float, float, float] = PAPER_NOISE_VARIANCE
    body_speed: bool = True

    def __post_init__(self):
        if len(self.variance) != 3 or not all(v >= 0 for v in self.variance):
            raise ValueError(f"sensor variances {self.variance!r} must be three values >= 0")

    @property
    def covariance(self) -> np.ndarray:
        """Noise covariance matrix (3, 3)."""
        return np.diag(self.variance)

    @staticmethod
    def true_output(state: np.ndarray) -> np.ndarray:
        """Noise-free ``[U, omega_f, omega_r]`` of a plant state (axle means)."""
        s = state
        return np.array([s[StateIndex.U],
                         0.5 * (s[StateIndex.OMEGA_1] + s[StateIndex.OMEGA_2]),
                         0.5 * (s[StateIndex.OMEGA_3] + s[StateIndex.OMEGA_4])])

    def measure(self, state: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One noisy measurement ``[U, omega_f, omega_r]`` [m/s, rad/s, rad/s]."""
        y = self.true_output(state) + rng.standard_normal(3) * np.sqrt(self.variance)
        if not self.body_speed:
            y[0] = np.nan
        return y


class ToothedWheelSensors:
    """Wheel speeds from a toothed ring, as production sensors read them (SPEC 12).

    Each axle's ring has ``teeth`` teeth; its angle is integrated from the
    true axle-mean wheel speed (trapezoid over each control period), and an
    edge passes at every multiple of ``2 pi / teeth``.  The reading is the
    tooth angle over the time between the last two edges (each edge time
    interpolated within its period), held until the next edge: at 1 km/h on
    a 48-tooth ring the edges are about 0.14 s apart.  Once the next edge is
    overdue the wheel has turned less than a tooth since the last one, and the
    reading is that bound, one tooth over the time since the last edge (as an
    ECU's wheel-speed channel reads it: a wheel that locks reads ever closer
    to 0, where the held reading would claim its old speed).  A wheel at
    constant speed is never overdue, so its reading is exact.  The car has
    been rolling before the stop begins: at the first reading an edge has just
    passed, one interval after the one before, and the reading is the wheel's
    speed; after ``timeout`` without an edge the reading is that of a standing
    wheel, 0.  (How sure a reading is, from its age:
    :class:`~dcee_abs.control.signals.RingReadingVariance`.)  Body speed: the
    Gaussian sensor of ``body`` (its U reading only;
    ``SpeedSensors(body_speed=False)`` for none).

    Parameters
    ----------
    teeth : int
        Teeth on each ring (48 common, 44 on some cars).
    body : SpeedSensors
        Where the U reading comes from.
    timeout : float
        Longest time without an edge before the reading is 0 [s].
    """

    def __init__(self, teeth: int = 48, body: SpeedSensors | None = None,
                 timeout: float = 0.5) -> None:
        if isinstance(teeth, bool) or not isinstance(teeth, (int, np.integer)) or not \
                4 <= teeth <= 1000:
            raise ValueError(f"teeth {teeth!r} must be an integer from 4 to 1000")
        if not timeout > 0:
            raise ValueError(f"timeout {timeout!r} s must be > 0")
        self.teeth = int(teeth)
        self.body = body or SpeedSensors()
        self.timeout = float(timeout)
        #: The wheel-speed reading's error is quantisation and delay, not noise; the
        #: filters are told the Gaussian sensor's variances (a modelling choice).
        self.variance = self.body.variance
        self.reset()

    def reset(self, dt: float | None = None) -> None:
        """Start a run; ``dt`` is the control period [s] (default 1 ms)."""
        self.dt = 1e-3 if dt is None else float(dt)
        self._t = 0.0
        self._omega = None                         # last true axle speeds [rad/s]
        self._angle = np.zeros(2)                  # ring angles [rad] since the start
        self._edges = [[], []]                     # times of the last two edges per axle
        self._reading = np.full(2, np.nan)

    def describe(self) -> str:
        return f"toothed:teeth={self.teeth}"

    def measure(self, state: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``[U, omega_f, omega_r]``: U from the body sensor, the wheels from the rings."""
        y = self.body.measure(state, rng)
        omega = SpeedSensors.true_output(state)[1:]
        pitch = 2.0 * np.pi / self.teeth
        if self._omega is None:                 # rolling before: an edge has just passed
            for i in range(2):
                if omega[i] > 0.0:
                    self._edges[i] = [-pitch / omega[i], 0.0]
                    self._reading[i] = omega[i]
        else:
            t0, t1 = self._t, self._t + self.dt
            a0 = self._angle.copy()
            self._angle = a0 + 0.5 * (self._omega + omega) * self.dt
            for i in range(2):
                first = np.floor(a0[i] / pitch) + 1
                last = np.floor(self._angle[i] / pitch)
                for n in np.arange(first, last + 1):          # edges within this period
                    frac = (n * pitch - a0[i]) / (self._angle[i] - a0[i])
                    edges = self._edges[i]
                    edges.append(t0 + frac * (t1 - t0))
                    del edges[:-2]
                    if len(edges) == 2:
                        self._reading[i] = pitch / (edges[1] - edges[0])
                edges = self._edges[i]
                since = t1 - (edges[-1] if edges else 0.0)
                if since > self.timeout:
                    self._reading[i] = 0.0
                elif self._reading[i] * since > pitch:      # overdue: under a tooth since
                    self._reading[i] = pitch / since
            self._t = t1
        self._omega = omega
        y[1:] = self._reading
        return y


def make_sensors(wheel: str = "gaussian", body_speed: bool = True):
    """Sensors from their text form: ``gaussian`` (the paper's) or ``toothed[:teeth=N]``,
    with or without a body-speed sensor; ``InputError`` naming what is wrong."""
    from .errors import InputError
    body = SpeedSensors(body_speed=bool(body_speed))
    if not isinstance(wheel, str):
        raise InputError(f"wheel sensor {wheel!r}: give gaussian or toothed[:teeth=N]")
    name, _, rest = wheel.strip().partition(":")
    if name == "gaussian" and not rest:
        return body
    if name != "toothed":
        raise InputError(f"unknown wheel sensor {wheel!r}: give gaussian or toothed[:teeth=N]")
    teeth = 48
    if rest:
        key, eq, value = rest.partition("=")
        if key.strip() != "teeth" or not eq:
            raise InputError(f"wheel sensor {wheel!r}: the setting is teeth=N")
        try:
            teeth = int(value)
        except ValueError:
            raise InputError(f"wheel sensor {wheel!r}: teeth {value!r} is not an integer") from None
    try:
        return ToothedWheelSensors(teeth, body=body)
    except ValueError as exc:
        raise InputError(f"wheel sensor {wheel!r}: {exc}") from None
