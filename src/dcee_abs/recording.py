"""Recording a run: named time series, one sample per control period.

:class:`Recorder` takes what the closed loop sees at each period (the
environment's state and outputs, the torque applied, the controller's and the
estimator's diagnostics) into preallocated arrays that grow as needed, and
hands them back trimmed to the run's length.  Units of the plant signals are in
:data:`SIGNAL_UNITS`; controller diagnostics are stored as ``ctrl_<field>`` and
estimates as ``est_<field>``, ``est_std_<field>``, ``est_min_<field>``,
``est_max_<field>`` and ``est_diag_<field>``.
"""

from __future__ import annotations

import numpy as np

from .estimation.particles import FIELDS
from .vehicle.plant import StateIndex

#: Logged signals and their units.
SIGNAL_UNITS: dict[str, str] = {
    "time": "s",
    "x": "m",                 # travel of the body origin
    "U": "m/s",               # body longitudinal speed
    "V_front": "m/s",         # ground speed at the front contact patches
    "omega_front": "rad/s",
    "omega_rear": "rad/s",
    "kappa_front": "-",
    "kappa_rear": "-",
    "Fz_front": "N",          # axle totals (two tyres)
    "Fz_rear": "N",
    "Fx_front": "N",
    "Fx_rear": "N",
    "peak_front": "N",        # mu_peak of the surface times the axle load
    "peak_rear": "N",
    "torque": "N m",          # brake torque per front wheel, as commanded
    "brake_torque": "N m",    # ... and as the actuator applied it (period mean)
    "torque_rear": "N m",     # the same per rear wheel (0: the paper's front-only braking)
    "brake_torque_rear": "N m",
    "pitch": "rad",
    "heave": "m",
    "y_U": "m/s",             # measurements
    "y_omega_front": "rad/s",
    "y_omega_rear": "rad/s",
    "surface_B": "-",         # Magic Formula coefficients under the front axle,
    "surface_C": "-",         # at the load of a front tyre (a .tir tyre's depend on it)
    "surface_D": "-",
    "surface_E": "-",
    "surface_index": "-",     # which surface of the road: 0, 1, ... as the car meets them
}

#: Samples preallocated at first; the arrays double when full.
_FIRST_CAPACITY = 4096


class Recorder:
    """Time series of one run, one sample per control period.

    Parameters
    ----------
    controller_fields : sequence of str
        Keys of the controller's diagnostics record (stored as ``ctrl_<key>``).
    estimator_fields : sequence of str or None
        Keys of the estimator's diagnostics record, or None when no estimator
        is watched.
    capacity : int
        Samples expected (the run's longest); storage starts at the smaller of
        this and 4096 and doubles when needed.
    """

    def __init__(self, controller_fields=(), estimator_fields=None, capacity: int = 1024):
        names = list(SIGNAL_UNITS)
        names += [f"ctrl_{f}" for f in controller_fields]
        self.watching_estimator = estimator_fields is not None
        if self.watching_estimator:
            for prefix in ("est_", "est_std_", "est_min_", "est_max_"):
                names += [f"{prefix}{f}" for f in FIELDS]
            names += [f"est_diag_{f}" for f in estimator_fields]
        self._controller_fields = tuple(controller_fields)
        self._surface_ids: dict[int, tuple[int, object]] = {}
        self._n = max(1, min(int(capacity), _FIRST_CAPACITY))
        self._data = {name: np.empty(self._n) for name in names}
        self._step_us = np.empty(self._n)
        self._est_us = np.empty(self._n)
        self.k = 0

    def _grow(self) -> None:
        self._n *= 2
        self._data = {name: _grown(arr, self._n) for name, arr in self._data.items()}
        self._step_us = _grown(self._step_us, self._n)
        self._est_us = _grown(self._est_us, self._n)

    def estimate(self, k: int, posterior, diagnostics, step_us: float) -> None:
        """The estimator's belief at sample ``k``: mean, spread, extremes, record, step time."""
        if k >= self._n:
            self._grow()
        d = self._data
        mean, std, lo, hi = posterior.mean, posterior.std, posterior.minimum, posterior.maximum
        for i, f in enumerate(FIELDS):
            d[f"est_{f}"][k] = mean[i]
            d[f"est_std_{f}"][k] = std[i]
            d[f"est_min_{f}"][k] = lo[i]
            d[f"est_max_{f}"][k] = hi[i]
        for name, value in diagnostics.items():
            d[f"est_diag_{name}"][k] = value
        self._est_us[k] = step_us

    def sample(self, env, torque: float, step_us: float, diagnostics=None,
               torque_rear: float = 0.0) -> None:
        """The environment's current sample with the torques chosen for it [N m]
        (each front wheel; each rear wheel).

        ``step_us``: wall time of the controller's step [microseconds];
        ``diagnostics``: the controller's record (keys ``controller_fields``).
        """
        k = self.k
        if k >= self._n:
            self._grow()
        d = self._data
        s, out, y, surface = env.state, env.outputs, env.measurement, env.front_surface
        d["time"][k] = env.t
        d["x"][k] = s[StateIndex.X]
        d["U"][k] = s[StateIndex.U]
        d["V_front"][k] = out.V[0]
        d["omega_front"][k] = 0.5 * (s[StateIndex.OMEGA_1] + s[StateIndex.OMEGA_2])
        d["omega_rear"][k] = 0.5 * (s[StateIndex.OMEGA_3] + s[StateIndex.OMEGA_4])
        d["kappa_front"][k] = out.kappa[0]
        d["kappa_rear"][k] = out.kappa[2]
        d["Fz_front"][k] = out.Fz[0] + out.Fz[1]
        d["Fz_rear"][k] = out.Fz[2] + out.Fz[3]
        d["Fx_front"][k] = out.Fx[0] + out.Fx[1]
        d["Fx_rear"][k] = out.Fx[2] + out.Fx[3]
        d["peak_front"][k] = out.mu_peak[0] * (out.Fz[0] + out.Fz[1])
        d["peak_rear"][k] = out.mu_peak[2] * (out.Fz[2] + out.Fz[3])
        d["torque"][k] = torque
        d["torque_rear"][k] = torque_rear
        d["pitch"][k] = s[StateIndex.PHI]
        d["heave"][k] = s[StateIndex.Z]
        d["y_U"][k] = y[0]
        d["y_omega_front"][k] = y[1]
        d["y_omega_rear"][k] = y[2]
        (d["surface_B"][k], d["surface_C"][k], d["surface_D"][k],
         d["surface_E"][k]) = surface.coefficients_at(out.Fz[0])
        seen = self._surface_ids.setdefault(id(surface), (len(self._surface_ids), surface))
        d["surface_index"][k] = seen[0]
        for f in self._controller_fields:
            d[f"ctrl_{f}"][k] = diagnostics[f]
        self._step_us[k] = step_us
        self.k = k + 1

    def applied(self, torque: float, torque_rear: float = 0.0) -> None:
        """The torques the actuators applied over the last sampled period [N m]."""
        self._data["brake_torque"][self.k - 1] = torque
        self._data["brake_torque_rear"][self.k - 1] = torque_rear

    def signals(self) -> dict[str, np.ndarray]:
        """Every series, trimmed to the samples taken (copies)."""
        k = self.k
        return {name: arr[:k].copy() for name, arr in self._data.items()}

    @property
    def step_us(self) -> np.ndarray:
        """Controller step times [microseconds], one per sample."""
        return self._step_us[:self.k].copy()

    @property
    def estimator_step_us(self) -> np.ndarray:
        """Estimator step times [microseconds], one per sample."""
        return self._est_us[:self.k].copy()


def _grown(arr: np.ndarray, n: int) -> np.ndarray:
    new = np.empty(n)
    new[:arr.size] = arr
    return new
