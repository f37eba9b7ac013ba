"""Run metrics and the physical bound on stopping distance (SPEC 8).

The bound is the best any controller can do with front-only braking and
quasi-static load transfer: the front tyres at peak friction ``mu*`` carry
``F_zf = m g (x_G - b)/L + m a h / L``, so ``m a = mu* F_zf`` gives::

    a* = mu* g ((x_G - b) / L) / (1 - mu* h / L)       (x_G = 0: |b| / L)
    d* = (v0^2 - v_stop^2) / (2 a*)

and, on a changing road, the same piecewise in time or distance.  Rear tyres and
wheel inertia are left out; the suspension transient can briefly beat the
quasi-static load, so a ratio a hair below 1 is possible.

:func:`brake_bound` is the same bound for a brake whose torque can rise only so
fast (the hydraulic preset of SPEC 12): the ramp at the start and the climb after
a change to more grip, which no controller of that brake can avoid.

With four-wheel braking (``brakes="all"``, SPEC 13) both axles are at their
peak, ``m a = mu*_f F_zf(a) + mu*_r F_zr(a)``: on one surface whose curve is
the same at every load, ``a* = mu* g``.  On a road that changes in distance
the surface under the front axle is taken for both (the rear axle meets a
change ``L`` later: for a few tenths of a second around a change the bound is
off by what that axle's share would have gained or lost).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .errors import InputError
from .road.schedule import ChangingRoad, Road
from .vehicle._kernels import force_with_load_transfer, quasi_static_tyre_loads
from .vehicle.params import VehicleParams

#: Front slip magnitude above which a wheel counts as locked [-].
LOCK_SLIP = 0.5
#: Body speed below which lock is not counted [m/s].
LOCK_MIN_SPEED = 2.0
#: FMVSS 135's speed above which no wheel may lock for longer than 0.1 s [m/s] (15 km/h).
FMVSS_LOCK_SPEED = 15.0 / 3.6
#: FMVSS 135's longest wheel lock above that speed [s].
FMVSS_LOCK_TIME = 0.1


#: Which wheels brake: the paper's front axle, or all four (SPEC 13).
BRAKES = ("front", "all")


def check_brakes(brakes) -> str:
    """``brakes`` if it is one of :data:`BRAKES`; ``InputError`` naming it otherwise."""
    if brakes not in BRAKES:
        raise InputError(f"brakes {brakes!r}: give front (the paper's) or all")
    return brakes


def decel_bound(mu_peak: float, vehicle: VehicleParams, brakes: str = "front") -> float:
    """Largest steady deceleration [m/s^2] with front-only or four-wheel braking.

    Parameters
    ----------
    mu_peak : float
        Peak friction coefficient of the surface under the front axle [-].
    vehicle : VehicleParams
    brakes : {"front", "all"}
        The braked wheels (``"all"``: both axles at ``mu_peak``, ``a* = mu_peak g``).
    """
    v = vehicle
    if not mu_peak * v.h < v.L:
        raise InputError(f"peak friction {mu_peak:g} would tip the car over (mu h / L >= 1)")
    # The braked axles at -mu_peak, the load transferred (vehicle._kernels).
    rear = -mu_peak if check_brakes(brakes) == "all" else 0.0
    F_X = force_with_load_transfer(-mu_peak, rear, v.m * v.g, v.lever_front, v.lever_rear,
                                   v.L, v.h)
    return -F_X / v.m


def surface_decel_bound(surface, vehicle: VehicleParams, brakes: str = "front") -> float:
    """:func:`decel_bound` on ``surface`` [m/s^2], its peak friction at the axle loads.

    For a surface whose curve is the same at every load this is
    ``decel_bound(surface.peak_friction, vehicle, brakes)``.  For a
    load-dependent one (a ``.tir`` tyre) the loads and the peak friction at
    them depend on each other: ``m a = 2 mu*(F_zf(a)) F_zf(a)`` (front only;
    plus ``2 mu*(F_zr(a)) F_zr(a)`` with all brakes) with the quasi-static tyre
    loads at ``F_X = -m a``, solved for ``a`` (Brent's method, to 1e-10
    relative).
    """
    if not getattr(surface, "load_dependent", False):
        return decel_bound(surface.peak_friction, vehicle, brakes)
    four = check_brakes(brakes) == "all"
    from scipy.optimize import brentq
    v = vehicle
    mg = v.m * v.g

    def residual(a):                 # braking force the braked tyres offer, minus m a
        Fzf, Fzr = quasi_static_tyre_loads(-v.m * a, mg, v.lever_front, v.lever_rear, v.h,
                                           0.5 / v.L)
        offered = 2.0 * surface.peak_at(Fzf)[1] * Fzf
        if four:
            offered += 2.0 * surface.peak_at(Fzr)[1] * Fzr
        return offered - v.m * a

    hi = v.g
    while residual(hi) > 0:          # more grip than 1 g: widen the bracket
        hi *= 2.0
        if hi > 100 * v.g:
            raise InputError(f"surface {surface.name!r}: no braking equilibrium below 100 g")
    return float(brentq(residual, 1e-9, hi, xtol=1e-12, rtol=1e-10))


@dataclass(frozen=True)
class BrakingBound:
    """The analytic bound of a stop.

    Attributes
    ----------
    distance : float
        Shortest stopping distance to ``v_stop`` [m].
    time : float
        Stop time of that ideal stop [s].
    """

    distance: float
    time: float


def stopping_bound(road: Road, v0: float, v_stop: float, vehicle: VehicleParams,
                   brakes: str = "front") -> BrakingBound:
    """Shortest stop from ``v0`` to ``v_stop`` [m/s] on ``road``, piecewise exact,
    braking the front wheels (the paper's) or all four (``brakes="all"``).

    The roads of :mod:`~dcee_abs.road.schedule` (one surface, changes in time or
    in distance) are solved in closed form, segment by segment (for a change in
    distance, the front axle's surface sets the bound); any other road is
    integrated with 0.1 ms steps of constant deceleration.
    """
    if v0 <= v_stop:
        return BrakingBound(0.0, 0.0)
    if not isinstance(road, ChangingRoad):
        return _integrated_bound(road, v0, v_stop, vehicle, brakes)
    t = x = 0.0
    v = v0
    in_time = road.unit == "s"
    ends = (*road.changes, math.inf)
    for surface, end in zip(road.surfaces, ends):
        a = surface_decel_bound(surface, vehicle, brakes)
        if in_time:
            if v - a * (end - t) <= v_stop:            # stops on this segment
                return BrakingBound(x + (v ** 2 - v_stop ** 2) / (2 * a), t + (v - v_stop) / a)
            span = end - t
            x, v, t = x + (v * span - 0.5 * a * span ** 2), v - a * span, end
        else:
            if (v ** 2 - v_stop ** 2) / (2 * a) <= end - x:
                return BrakingBound(x + (v ** 2 - v_stop ** 2) / (2 * a), t + (v - v_stop) / a)
            v_end = math.sqrt(v ** 2 - 2 * a * (end - x))
            x, v, t = end, v_end, t + (v - v_end) / a
    raise AssertionError("unreachable: the last segment has no end")


def _integrated_bound(road, v0, v_stop, vehicle, brakes="front", h=1e-4, t_max=600.0):
    t = x = 0.0
    v = v0
    while t < t_max:
        front, _ = road.surfaces_at(t, x, x - vehicle.L)
        a = surface_decel_bound(front, vehicle, brakes)
        if v - a * h <= v_stop:
            tau = (v - v_stop) / a
            return BrakingBound(x + v * tau - 0.5 * a * tau ** 2, t + tau)
        x += v * h - 0.5 * a * h * h
        v -= a * h
        t += h
    raise InputError("the ideal car does not stop within 600 s on this road")


def brake_bound(road: Road, v0: float, v_stop: float, vehicle: VehicleParams, actuator,
                h: float = 1e-4, t_max: float = 600.0) -> BrakingBound:
    """Shortest stop with front brakes whose torque can rise only so fast (SPEC 12).

    The analytic bound (:func:`stopping_bound`) with the front axle's force also at
    most ``2 T(t) / R``, where the torque ``T`` of each front brake stays 0 for
    the actuator's dead time and then rises at most at its ``rate`` [N m/s] (and
    to at most ``vehicle.brake_torque_max``); it follows the peak down at once
    when the road gets worse.  So it counts the ramp at the start and the climb
    after a change to more grip, which no controller of this brake can avoid,
    and nothing else.  Left out, as each only lengthens a real stop: the lag's
    time constant (a command at the torque limit rises at the rate to within
    ``rate tau`` of it: 2700 N m for the preset) and the torque's fall after a
    change to less grip.  Left out too, as in :func:`stopping_bound`: the
    wheels' own spin-down, which can lend the tyres at most ``2 I_w kappa* v0 /
    R^2`` of impulse (0.3 % of the car's momentum on dry, slip 0.17), so a ratio
    a hair below 1 is possible.  Integrated in steps of ``h`` [s] of constant
    deceleration.

    Parameters
    ----------
    road : Road
    v0, v_stop : float
        Start and stop speeds [m/s].
    vehicle : VehicleParams
    actuator : IdealBrake, HydraulicBrake or str
        The brake (:func:`~dcee_abs.vehicle.actuator.parse_actuator` text too);
        the ideal brake gives :func:`stopping_bound` itself.

    Returns
    -------
    BrakingBound
    """
    from .vehicle.actuator import IdealBrake, parse_actuator
    actuator = parse_actuator(actuator)
    if isinstance(actuator, IdealBrake):
        return stopping_bound(road, v0, v_stop, vehicle)
    if v0 <= v_stop:
        return BrakingBound(0.0, 0.0)
    v = vehicle
    to_decel = 2.0 / (v.R * v.m)          # front axle: two brakes, force 2 T / R
    peaks: dict[int, float] = {}
    x = T = 0.0
    speed = v0
    for k in range(math.ceil(t_max / h)):
        t = k * h                           # (not a running sum: a change at 1 s is met on time)
        front, _ = road.surfaces_at(t, x, x - v.L)
        a_peak = peaks.get(id(front))
        if a_peak is None:
            a_peak = peaks[id(front)] = surface_decel_bound(front, v)
        T_start = T
        if t + h > actuator.dead:          # rising at the rate once the dead time is over
            T = min(T + actuator.rate * (t + h - max(t, actuator.dead)), v.brake_torque_max)
        T = min(T, a_peak / to_decel)      # no use beyond the peak
        a = min(a_peak, to_decel * 0.5 * (min(T_start, a_peak / to_decel) + T))
        if a > 0 and speed - a * h <= v_stop:
            tau = (speed - v_stop) / a
            return BrakingBound(x + speed * tau - 0.5 * a * tau ** 2, t + tau)
        x += speed * h - 0.5 * a * h * h
        speed -= a * h
    raise InputError(f"the brake {actuator.describe()} does not stop the ideal car within "
                     f"{t_max:g} s on this road")


@dataclass(frozen=True)
class RunMetrics:
    """Figures of one braking run (SPEC 8).

    Attributes
    ----------
    stopped : bool
        Whether the body speed reached ``v_stop`` before ``t_max``.
    stop_time_s : float or None
        Time to reach ``v_stop`` [s], interpolated within the last period.
    stop_distance_m : float or None
        Distance travelled by then [m].
    mean_decel_mps2 : float or None
        ``(v0 - v_stop) / stop_time`` [m/s^2].
    peak_abs_slip, mean_abs_slip : float
        Largest and mean front slip magnitude while braking [-].
    wheel_lock_s : float
        Time with a wheel at ``|kappa| > 0.5`` while ``U > 2 m/s`` [s] (the front
        wheels, or a rear one when the rear brakes too).
    wheel_lock_longest_s : float
        Longest continuous time with a wheel at ``|kappa| > 0.5`` while
        ``U > 15 km/h`` [s] (SPEC 11; FMVSS 135 allows 0.1 s).
    friction_utilisation_mean : float
        Mean of ``|F_x,front| / (mu_peak F_z,front)`` while braking [-].
    bound_distance_m, bound_time_s : float
        The analytic bound of the same stop [m], [s].
    distance_ratio : float or None
        ``stop_distance / bound_distance`` [-].
    controller_step_us_median, controller_step_us_p99 : float
        Wall time of one controller step [microseconds].
    """

    stopped: bool
    stop_time_s: float | None
    stop_distance_m: float | None
    mean_decel_mps2: float | None
    peak_abs_slip: float
    mean_abs_slip: float
    wheel_lock_s: float
    wheel_lock_longest_s: float
    friction_utilisation_mean: float
    bound_distance_m: float
    bound_time_s: float
    distance_ratio: float | None
    controller_step_us_median: float
    controller_step_us_p99: float

    def as_dict(self) -> dict:
        return asdict(self)


def longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of consecutive True values in ``mask``."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return int((edges[1::2] - edges[::2]).max()) if edges.size else 0


def compute_metrics(signals: dict[str, np.ndarray], dt: float, v0: float, v_stop: float,
                    stop_time: float | None, stop_distance: float | None,
                    bound: BrakingBound, step_us: np.ndarray) -> RunMetrics:
    """Metrics from the logged time series of a run (see :func:`~dcee_abs.simulate`)."""
    U = signals["U"]
    braking = U > v_stop
    kappa = np.abs(signals["kappa_front"][braking])
    # A wheel of either axle past the lock slip (the rear wheels only lock when braked).
    slip = np.maximum(np.abs(signals["kappa_front"]), np.abs(signals["kappa_rear"]))
    locked = (slip > LOCK_SLIP) & (U > LOCK_MIN_SPEED)
    peak = signals["peak_front"][braking]
    util = np.abs(signals["Fx_front"][braking]) / np.where(peak > 0, peak, np.inf)
    stopped = stop_time is not None
    return RunMetrics(
        stopped=stopped,
        stop_time_s=stop_time,
        stop_distance_m=stop_distance,
        mean_decel_mps2=(v0 - v_stop) / stop_time if stopped and stop_time > 0 else None,
        peak_abs_slip=float(kappa.max()) if kappa.size else 0.0,
        mean_abs_slip=float(kappa.mean()) if kappa.size else 0.0,
        wheel_lock_s=float(locked.sum() * dt),
        wheel_lock_longest_s=longest_run((slip > LOCK_SLIP) & (U > FMVSS_LOCK_SPEED)) * dt,
        friction_utilisation_mean=float(util.mean()) if util.size else 0.0,
        bound_distance_m=bound.distance,
        bound_time_s=bound.time,
        distance_ratio=(stop_distance / bound.distance
                        if stopped and bound.distance > 0 else None),
        controller_step_us_median=float(np.median(step_us)) if step_us.size else 0.0,
        controller_step_us_p99=float(np.percentile(step_us, 99)) if step_us.size else 0.0,
    )


#: Step at which the paper quotes the state error ("below 0.5 % after 13 steps").
STATE_ERROR_STEP = 13
#: Relative band on D that counts as re-converged after a surface change.
RECONVERGE_BAND = 0.10


def estimator_metrics(signals: dict[str, np.ndarray], step_us: np.ndarray) -> dict:
    """Estimation figures of a run with an observer.

    Returns
    -------
    dict
        ``state_rel_error_step13``: largest relative error of the posterior mean
        of U, omega_f, omega_r at step 13 [-]; ``D_rel_error_final`` [-];
        ``theta_final`` ``[B, C, D, E]``; ``resets`` (retrogressive resets);
        ``missing`` (measurements not used); ``resample_fraction`` [-];
        ``reconverge_time_s`` after a surface change: time from the change
        under the front axle until the D estimate stays within 10 % of the new
        D [s] (None if it never does, absent without a change);
        ``estimator_step_us_median`` and ``_p99`` [microseconds].
    """
    k = min(STATE_ERROR_STEP, signals["time"].size - 1)
    truth = [signals["U"][k], signals["omega_front"][k], signals["omega_rear"][k]]
    est = [signals["est_U"][k], signals["est_omega_f"][k], signals["est_omega_r"][k]]
    state_err = max(abs(e - t) / abs(t) for e, t in zip(est, truth))
    D_true, D_est = signals["surface_D"], signals["est_D"]
    out = {
        "state_rel_error_step13": float(state_err),
        "D_rel_error_final": float(abs(D_est[-1] - D_true[-1]) / D_true[-1]),
        "theta_final": [float(signals[f"est_{f}"][-1]) for f in ("B", "C", "D", "E")],
        "resets": int(signals["est_diag_resets"][-1]) if "est_diag_resets" in signals else 0,
        "missing": int(signals["est_diag_missing"][-1]) if "est_diag_missing" in signals else 0,
        "resample_fraction": (float(signals["est_diag_resampled"].mean())
                              if "est_diag_resampled" in signals else 0.0),
        "estimator_step_us_median": float(np.median(step_us[1:])) if step_us.size > 1 else 0.0,
        "estimator_step_us_p99": (float(np.percentile(step_us[1:], 99))
                                  if step_us.size > 1 else 0.0),
    }
    changes = _surface_changes(signals)
    if changes.size:
        i_switch = changes[0] + 1
        t = signals["time"]
        outside = np.abs(D_est[i_switch:] - D_true[i_switch:]) > RECONVERGE_BAND * D_true[i_switch:]
        if not outside.any():
            out["reconverge_time_s"] = 0.0
        elif outside[-1]:
            out["reconverge_time_s"] = None
        else:
            last_out = i_switch + int(np.flatnonzero(outside)[-1])
            out["reconverge_time_s"] = float(t[last_out + 1] - t[i_switch])
    return out


def _surface_changes(signals) -> np.ndarray:
    """Samples after which the surface under the front axle changes (by the recorded
    ``surface_index``; by ``surface_D`` in series recorded without it)."""
    key = "surface_index" if "surface_index" in signals else "surface_D"
    return np.flatnonzero(np.diff(signals[key]) != 0)


def friction_tracking_error(signals: dict[str, np.ndarray], settle: float = 0.3,
                            min_speed: float = LOCK_MIN_SPEED) -> float | None:
    """Mean of ``mu_peak - |F_x| / F_z`` at the front in steady state [-].

    Steady state: from ``settle`` seconds after the last change of surface under the
    front axle (or after the start) while the body is faster than ``min_speed``.
    The paper claims at most 0.02 (Section V-B).  None when no sample qualifies.
    """
    t = signals["time"]
    changes = _surface_changes(signals)
    t0 = (t[changes[-1] + 1] if changes.size else 0.0) + settle
    steady = (t >= t0) & (signals["U"] > min_speed)
    if not steady.any():
        return None
    gap = (signals["peak_front"] - np.abs(signals["Fx_front"]))[steady] / signals["Fz_front"][steady]
    return float(np.mean(gap))
