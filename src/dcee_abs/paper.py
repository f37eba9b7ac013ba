"""The paper's numbers, in one place: Tables 1-2, its sensor noise and prior, its results.

Sullivan, Jiang, Mavros, Chen, *An Exploration-Exploitation Approach to Anti-lock
Brake Systems*.  The library's defaults (:class:`~dcee_abs.vehicle.VehicleParams`,
the surfaces ``DRY``, ``WET``, ``SNOW``, the sensors, the filter's prior) are
built from these; ``dcee-abs reproduce`` and the studies print the results
below beside ours.  Units as the paper means them (where it prints kg/m^3 for
an inertia or N/m^2 for a damping rate, the unit here is the physical one;
``docs/decisions.md``).
"""

from __future__ import annotations

#: Table 1, the Jaguar XJ: name -> (value, unit), keys as in ``VehicleParams``.
TABLE_1: dict[str, tuple[float, str]] = {
    "m": (1838.35, "kg"),
    "I_yy": (3983.0, "kg m^2"),
    "a": (1.455, "m"),
    "b": (-1.575, "m"),
    "h": (0.4427, "m"),
    "x_G": (0.0, "m"),
    "k_f": (20090.0, "N/m"),
    "k_r": (22700.0, "N/m"),
    "c_f": (2000.0, "N s/m"),
    "c_r": (2260.0, "N s/m"),
    "R": (0.29, "m"),
    "I_w": (1.25, "kg m^2"),
    "g": (9.81, "m/s^2"),
}

#: Table 2, Magic Formula coefficients ``(B, C, D, E)`` of the three roads.
TABLE_2: dict[str, tuple[float, float, float, float]] = {
    "dry": (5.0, 1.4601, 1.3, -10.3522),
    "wet": (10.695, 1.4, 0.8, -3.5),
    "snow": (20.0, 1.5354, 0.3, 0.8525),
}

#: Section V: measurement noise variances of ``[U, omega_f, omega_r]``
#: [m^2/s^2, rad^2/s^2, rad^2/s^2].
SENSOR_NOISE_VARIANCE: tuple[float, float, float] = (0.2, 0.5, 0.5)

#: Section V: the prior.  Half-widths around the first measurement of U [m/s],
#: omega_f, omega_r [rad/s], and the ranges of B, C, D, E [-].
PRIOR_STATE_HALFWIDTH: tuple[float, float, float] = (2.0, 3.5, 3.5)
PRIOR_RANGES: dict[str, tuple[float, float]] = {
    "B": (4.0, 21.0), "C": (1.2601, 1.601), "D": (0.2, 1.6), "E": (-12.0, 2.0)}

#: Section IV-B, V: DCEE's predicted-observation particles and force noise [N].
DCEE_M = 40
DCEE_SIGMA_F = 250.0

#: Section V: the headline results, as the paper reports them.
RESULTS: dict[str, float] = {
    "dcee_time": 2.274,            # s, DCEE stop from 20 m/s on dry
    "dcee_distance": 24.45,        # m
    "csp_slower": 0.150,           # CSP's stop time over DCEE's, minus one
    "csp_longer": 2.09,            # m, CSP's stop distance minus DCEE's
    "bisection_slower": 0.117,
    "bisection_longer": 1.56,      # m
    "state_error": 0.005,          # relative state error after 13 steps, below this
    "tracking_error": 0.02,        # friction tracking error in steady state, at most
    "reconverge_with": 0.1,        # s, re-convergence after dry to wet, retrogressive on
    "reconverge_without": 1.5,     # s, about this without it
}
