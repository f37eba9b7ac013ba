"""Sensor faults (SPEC 12): a wrapper that spoils the measurements of any sensors.

One grammar for the command line and campaigns, ``KIND:SIGNAL[:VALUE]@START[+DURATION]``:

========  ==============================================  =====================
kind      what the reading becomes while the fault lasts  value
========  ==============================================  =====================
dropout   missing (NaN)                                    -
nan       NaN                                              -
zero      0                                                -
stuck     the last reading before the fault, held          -
bias      reading + b, or reading times (1 + p/100)         ``+0.5`` or ``+10%``
spike     reading + k sigma of that signal's noise          ``10sigma`` (default 10)
noise     reading + noise of (k - 1) times its variance    ``x10`` (default 10)
========  ==============================================  =====================

``SIGNAL`` is ``U``, ``omega_f``, ``omega_r`` or ``all``; ``START`` and
``DURATION`` are in seconds (``@0.3+0.05``); without a duration the fault
lasts to the end of the run, except a spike, which is one sample.  Examples:
``bias:U:+10%@0``, ``stuck:omega_f@0.3``, ``dropout:all@0.3+0.05``,
``spike:omega_f:10sigma@0.4``, ``noise:all:x10@0``, ``zero:omega_r@0.3``,
``nan:U@0.3+0.2``.

:class:`FaultySensors` wraps a sensor object (``measure(state, rng)``,
``variance``) and applies its faults in the order given; it counts its own
measurements (one per control period, from :meth:`FaultySensors.reset`) to
know the time.  The noise burst draws from the sensors' own random stream.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .errors import InputError

#: Kinds of fault and whether each takes a value.
KINDS = ("dropout", "nan", "zero", "stuck", "bias", "spike", "noise")
#: Signals of a measurement, by name, and their index in ``[U, omega_f, omega_r]``.
SIGNALS = {"U": (0,), "omega_f": (1,), "omega_r": (2,), "all": (0, 1, 2)}

_TEXT = re.compile(r"^(?P<kind>[a-z]+):(?P<signal>[A-Za-z_]+)(?::(?P<value>[^@]+))?"
                   r"@(?P<start>[^+]+)(?:\+(?P<duration>.+))?$")


@dataclass(frozen=True)
class Fault:
    """One fault: what, on which signal, how much, from when, for how long.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    signal : str
        ``U``, ``omega_f``, ``omega_r`` or ``all``.
    start : float
        Time it begins [s].
    duration : float
        How long it lasts [s] (``inf``: to the end; a spike without one: one sample).
    offset : float
        Bias added [signal units] (``bias``).
    scale : float
        Relative bias [-] (``bias`` with ``%``: 0.1 for ``+10%``).
    k : float
        Sigmas of a spike, or variance factor of a noise burst [-].
    """

    kind: str
    signal: str
    start: float
    duration: float = math.inf
    offset: float = 0.0
    scale: float = 0.0
    k: float = 10.0

    def active(self, t: float, dt: float) -> bool:
        if self.kind == "spike" and self.duration == math.inf:
            return self.start <= t < self.start + dt * (1 - 1e-9)
        return self.start <= t < self.start + self.duration

    def text(self) -> str:
        value = {"bias": (f"{self.scale * 100:+g}%" if self.scale else f"{self.offset:+g}"),
                 "spike": f"{self.k:g}sigma", "noise": f"x{self.k:g}"}.get(self.kind)
        end = "" if self.duration == math.inf else f"+{self.duration:g}"
        return f"{self.kind}:{self.signal}" + (f":{value}" if value else "") + \
            f"@{self.start:g}{end}"


def _number(text: str, what: str, fault: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"fault {fault!r}: {what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"fault {fault!r}: {what} {text!r} must be finite")
    return value


def parse_fault(text) -> Fault:
    """A :class:`Fault` from its text (module doc), or ``InputError`` naming what is wrong."""
    if isinstance(text, Fault):
        return text
    if not isinstance(text, str):
        raise InputError(f"fault {text!r} must be text such as 'bias:U:+10%@0'")
    m = _TEXT.match(text.strip())
    if m is None:
        raise InputError(f"fault {text!r}: write KIND:SIGNAL[:VALUE]@START[+DURATION], "
                         "for example bias:U:+10%@0 or dropout:all@0.3+0.05")
    kind, signal, value = m["kind"], m["signal"], m["value"]
    if kind not in KINDS:
        raise InputError(f"fault {text!r}: unknown kind {kind!r}: choose from {', '.join(KINDS)}")
    if signal not in SIGNALS:
        raise InputError(f"fault {text!r}: unknown signal {signal!r}: choose from "
                         f"{', '.join(SIGNALS)}")
    start = _number(m["start"], "start", text)
    if start < 0:
        raise InputError(f"fault {text!r}: start {m['start']!r} s must be >= 0")
    duration = math.inf
    if m["duration"] is not None:
        duration = _number(m["duration"], "duration", text)
        if duration <= 0:
            raise InputError(f"fault {text!r}: duration {m['duration']!r} s must be > 0")
    settings = {}
    if kind == "bias":
        if value is None:
            raise InputError(f"fault {text!r}: a bias needs a value such as +0.5 or +10%")
        if value.endswith("%"):
            settings["scale"] = _number(value[:-1], "bias", text) / 100.0
        else:
            settings["offset"] = _number(value, "bias", text)
    elif kind in ("spike", "noise"):
        if value is not None:
            raw = value[:-5] if kind == "spike" and value.endswith("sigma") else value
            raw = raw[1:] if kind == "noise" and raw.startswith("x") else raw
            settings["k"] = _number(raw, "size", text)
            if kind == "noise" and settings["k"] < 1:
                raise InputError(f"fault {text!r}: a noise burst multiplies the variance by "
                                 "x1 or more")
    elif value is not None:
        raise InputError(f"fault {text!r}: {kind} takes no value")
    return Fault(kind, signal, start, duration, **settings)


class FaultySensors:
    """Sensors with faults injected (module doc).

    Parameters
    ----------
    sensors : object
        The sensors spoiled (``measure(state, rng)`` and ``variance``).
    faults : sequence of Fault or str
        Applied in this order.
    dt : float
        Control period [s]: the time of the ``n``-th measurement since
        :meth:`reset` is ``n dt``.
    """

    def __init__(self, sensors, faults, dt: float = 1e-3) -> None:
        self.sensors = sensors
        self.faults = tuple(parse_fault(f) for f in faults)
        self.dt = float(dt)
        self.variance = tuple(getattr(sensors, "variance", (0.0, 0.0, 0.0)))
        self.reset()

    def reset(self, dt: float | None = None) -> None:
        """Start a run: the next measurement is at time 0 (``dt``: the control period [s])."""
        if dt is not None:
            self.dt = float(dt)
        self._n = 0
        self._last = None                  # the last reading before each stuck fault
        self._held: dict[int, np.ndarray] = {}

    def describe(self) -> str:
        return " ".join(f.text() for f in self.faults)

    def true_output(self, state):
        return self.sensors.true_output(state)

    def measure(self, state: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One measurement with the faults active now applied [m/s, rad/s, rad/s]."""
        t = self._n * self.dt
        self._n += 1
        y = np.array(self.sensors.measure(state, rng), dtype=float)
        clean = y.copy()
        sd = np.sqrt(np.asarray(self.variance, dtype=float))
        for i, f in enumerate(self.faults):
            idx = list(SIGNALS[f.signal])
            if not f.active(t, self.dt):
                continue
            if f.kind in ("dropout", "nan"):
                y[idx] = np.nan
            elif f.kind == "zero":
                y[idx] = 0.0
            elif f.kind == "stuck":
                held = self._held.setdefault(i, (self._last if self._last is not None
                                                 else clean).copy())
                y[idx] = held[idx]
            elif f.kind == "bias":
                y[idx] = y[idx] * (1.0 + f.scale) + f.offset
            elif f.kind == "spike":
                y[idx] = y[idx] + f.k * sd[idx]
            elif f.kind == "noise":
                y[idx] = y[idx] + rng.standard_normal(len(idx)) * sd[idx] * math.sqrt(f.k - 1)
        self._last = clean
        return y
