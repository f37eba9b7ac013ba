"""DCEE in closed loop against the bound and the paper's claims (SPEC 6, issue 4).

The default suite runs one dry stop; ``pytest -m slow`` runs every surface,
the changing roads and the speed sweep over several seeds.
"""

import numpy as np
import pytest

from dcee_abs import DRY, WET, DistanceSwitchRoad, TimeSwitchRoad, make_controller, simulate
from dcee_abs.metrics import friction_tracking_error

MPH = 0.44704


def _run(road, v0=20.0, seed=0):
    return simulate(make_controller("dcee"), road, v0, seed=seed)


def _widened_by(setting, values, roads):
    """``{(value, road): (stop distance [m], time the wide prior was first taken [s] or
    None)}`` of DCEE with ``setting=value`` from 20 m/s, seed 0; each run must stop
    without a lock over 0.1 s."""
    out = {}
    for value in values:
        for road in roads:
            r = simulate(make_controller("dcee", **{setting: value}), road, 20.0, seed=0)
            m = r.metrics
            assert m.stopped and m.wheel_lock_longest_s <= 0.1, (value, road)
            widened = r.signals["est_diag_widened"]
            out[value, road] = (m.stop_distance_m,
                                float(r.signals["time"][int(np.argmax(widened > 0))])
                                if widened.max() > 0 else None)
    return out


def test_dcee_dry_stop_no_lock_within_five_percent():
    m = _run("dry").metrics
    assert m.stopped and m.wheel_lock_s == 0.0
    assert m.distance_ratio <= 1.05


@pytest.mark.slow
@pytest.mark.parametrize("surface", ["dry", "wet", "snow"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dcee_fixed_surfaces(surface, seed):
    r = _run(surface, seed=seed)
    assert r.metrics.wheel_lock_s == 0.0 and r.metrics.distance_ratio <= 1.05
    # With DCEE's excitation the peak is identifiable (beside the oracle it is not).
    assert r.estimator["D_rel_error_final"] <= 0.05


@pytest.mark.slow
@pytest.mark.parametrize("road", [TimeSwitchRoad(DRY, WET, 0.5), DistanceSwitchRoad(DRY, WET, 9.0)],
                         ids=["time", "distance"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dcee_dry_to_wet_no_lock_and_tracks_the_peak(road, seed):
    r = _run(road, seed=seed)
    assert r.metrics.wheel_lock_s == 0.0
    assert friction_tracking_error(r.signals) <= 0.02          # the paper's steady-state claim


@pytest.mark.slow
@pytest.mark.parametrize("road", [TimeSwitchRoad(DRY, WET, 0.5), DistanceSwitchRoad(DRY, WET, 9.0)],
                         ids=["time", "distance"])
def test_dcee_dry_to_wet_within_five_percent(road):
    assert max(_run(road, seed=s).metrics.distance_ratio for s in range(4)) <= 1.05


@pytest.mark.slow
@pytest.mark.parametrize("mph", range(10, 101, 10))
def test_dcee_speed_sweep_never_locks(mph):
    m = _run("dry", v0=mph * MPH).metrics
    assert m.stopped and m.wheel_lock_s == 0.0


def test_dcee_told_the_hydraulic_preset_brakes_dry_within_ten_percent():
    """The brake's lag in the prediction (``brake_horizon``): with one period DCEE
    stopped at 1.22 of the bound on dry (two seeds, 0.9.4), every candidate looking
    alike one period after a command that had barely moved the brake."""
    m = simulate(make_controller("dcee"), "dry", 20.0, seed=0, actuator="hydraulic").metrics
    assert m.stopped and m.wheel_lock_longest_s <= 0.1
    assert m.distance_ratio <= 1.10
    off = simulate(make_controller("dcee", brake_horizon=False), "dry", 20.0, seed=0,
                   actuator="hydraulic").metrics
    assert off.distance_ratio > m.distance_ratio + 0.03


@pytest.mark.slow
def test_dcee_with_toothed_rings_brakes_dry_within_twelve_percent():
    """Toothed rings, ideal brake (0.9.8, ``ring_extrapolation``): the filter gets each
    ring reading carried to now.  Without it the filter saw the wheel 2-3 rad/s behind
    in the first ramp, the wheel overshot, and the belief settled on a sharp curve
    for 0.6 s: seeds 0-2 on dry 1.175, 1.092, 1.138 of the bound (0.9.7)."""
    from dcee_abs.sensors import ToothedWheelSensors
    m = simulate(make_controller("dcee"), "dry", 20.0, seed=0,
                 sensors=ToothedWheelSensors()).metrics
    assert m.stopped and m.wheel_lock_longest_s <= 0.1
    assert m.distance_ratio <= 1.12


@pytest.mark.slow
def test_with_rings_and_the_hydraulic_brake_the_ceiling_shortens_the_dry_stop():
    """The low-speed ceiling (0.9.19, on by default; with a lagging brake or toothed
    rings since 0.9.19, always since 0.9.20): on dry with both, seeds 0-2, 1.095 / 1.086 / 1.138 of the bound without
    it, 1.085 / 1.062 / 1.099 with it (by hand, 0.9.19): below 6 m/s the wheel
    cycled to lock every 0.15-0.2 s without it."""
    from dcee_abs.sensors import ToothedWheelSensors
    ratios = {}
    for ceiling in (None, False):
        for seed in range(3):
            m = simulate(make_controller("dcee", low_speed_ceiling=ceiling), "dry", 20.0,
                         seed=seed, sensors=ToothedWheelSensors(), actuator="hydraulic").metrics
            assert m.stopped and m.wheel_lock_longest_s <= 0.1, (ceiling, seed)
            ratios[ceiling, seed] = m.distance_ratio
    assert (np.mean([ratios[None, s] for s in range(3)])
            < np.mean([ratios[False, s] for s in range(3)]))


@pytest.mark.slow
def test_against_the_hydraulic_brake_a_release_that_looks_ahead_shortens_the_change():
    """The guard's release ends on the slip one brake response ahead (0.9.20; the
    hydraulic preset's dead time and lag, 12 ms): from dry to wet at 0.5 s, seeds 0-2,
    1.054 / 1.052 / 1.053 of the brake's bound without the lead, 1.050 / 1.048 / 1.044
    with it (by hand, 0.9.20): the brake no longer falls to 300-500 N m while the slip
    comes back after each release."""
    from dcee_abs.control.safety import LockGuard
    ratios = {}
    for lead in (1.0, 0.0):
        for seed in range(3):
            m = simulate(make_controller("dcee", guard=LockGuard(release_lead=lead)),
                         "dry->wet@0.5s", 20.0, seed=seed, actuator="hydraulic").metrics
            assert m.stopped and m.wheel_lock_longest_s <= 0.1, (lead, seed)
            ratios[lead, seed] = m.distance_ratio
    assert (np.mean([ratios[1.0, s] for s in range(3)])
            < np.mean([ratios[0.0, s] for s in range(3)]))


def test_the_ring_extrapolation_changes_nothing_with_the_paper_s_sensors():
    a = simulate(make_controller("dcee", particles=300), "wet", 10.0, seed=3, t_max=0.5)
    b = simulate(make_controller("dcee", particles=300, ring_extrapolation=False), "wet",
                 10.0, seed=3, t_max=0.5)
    assert np.array_equal(a["torque"], b["torque"])


def test_the_ring_windows_change_nothing_with_the_paper_s_sensors():
    a = simulate(make_controller("dcee", particles=300), "wet", 10.0, seed=3, t_max=0.5)
    b = simulate(make_controller("dcee", particles=300, ring_windows=True), "wet",
                 10.0, seed=3, t_max=0.5)
    assert np.array_equal(a["torque"], b["torque"])


@pytest.mark.slow
def test_dcee_weighing_ring_windows_stops_without_lock_with_either_brake():
    """``ring_windows`` (each particle's mean over a reading's tooth interval; off by
    default): with toothed rings on dry, seed 0, it stops without lock and its filter
    is never lost, with the ideal brake and the hydraulic preset (1.117 and 1.125 of
    the bound by hand at 0.9.10, against 1.073 and 1.105 without it; 1.2 is a sanity
    line, not a claim)."""
    from dcee_abs.sensors import ToothedWheelSensors
    for brake in ("ideal", "hydraulic"):
        r = simulate(make_controller("dcee", ring_windows=True), "dry", 20.0, seed=0,
                     sensors=ToothedWheelSensors(), actuator=brake)
        m = r.metrics
        assert m.stopped and m.wheel_lock_longest_s <= 0.1, brake
        assert m.distance_ratio <= 1.2, brake
        assert r.signals["est_diag_lost"].sum() == 0, brake


@pytest.mark.slow
def test_after_ice_to_dry_the_torque_climbs_to_dry_within_half_a_second():
    """Ice (peak 0.1) to dry after 15 m, seed 1: the change came 69 ms after a reset,
    the force gap stayed closed and the belief followed the torque up, 1.29 s to
    reach 2000 N m (0.9.8, 1.355 of the bound); since 0.9.9 the guard's sign that
    the road grips better than the peak it learnt on the ice resets the filter."""
    r = _run("12,1.5,0.1,0.5->dry@15m", seed=1)
    s, m = r.signals, r.metrics
    t = s["time"]
    change = t[int(np.flatnonzero(np.diff(s["surface_index"]) != 0)[0]) + 1]
    reached = t[int(np.argmax((t > change) & (s["torque"] >= 2000.0)))]
    assert m.stopped and m.wheel_lock_longest_s <= 0.1
    assert reached - change <= 0.5


@pytest.mark.slow
def test_on_a_sharp_world_curve_repeated_resets_take_the_wide_prior_within_a_second():
    """B 26, C 1.86 (past the first prior's C <= 1.6), seed 1: the worst run of the
    world campaign at 0.9.9 (1.516 of the oracle's distance).  Its filter was reset
    17 times, ten of them within one second, before the lost monitor took the wide
    prior at 2.5 s; since 0.9.10 four resets within a second take it."""
    r = _run("26.2359,1.86128,0.927807,-7.44944", seed=1)
    s, m = r.signals, r.metrics
    assert m.stopped and m.wheel_lock_longest_s <= 0.1
    widened = s["est_diag_widened"]
    assert widened.max() == 1.0 and s["time"][int(np.argmax(widened > 0))] < 1.0
    assert m.distance_ratio < 1.40             # 1.538 of the bound at 0.9.9


@pytest.mark.slow
def test_on_a_sharp_world_curve_two_resets_at_the_start_take_the_wide_prior():
    """B 21.5, C 1.85, E -14.6 (peak slip 0.025), seed 0: the paper's box cannot hold the
    curve, and at 0.9.24 five resets in the first 0.35 s came before the fourth within
    a second took the wide prior (1.279 of the oracle's distance in
    ``robustness_world200_0.9.24``).  With ``start_widen`` the second reset takes it,
    and the stop is shorter; on dry no two resets come that early and nothing changes
    (docs/robustness.md, 0.9.25).  (With 0.9.26's rounding, the same on every CPU, the
    wide prior comes with the third reset, at 0.223 s, without the rule and with the
    second, at 0.175 s, with it.)"""
    sharp = "21.4613,1.84502,1.14154,-14.6381"
    out = _widened_by("start_widen", (True, False), (sharp, "dry"))
    assert out[True, sharp][1] < min(0.25, out[False, sharp][1])
    assert out[True, sharp][0] < out[False, sharp][0]
    assert out[True, "dry"] == out[False, "dry"]


@pytest.mark.slow
def test_on_a_sharp_world_curve_the_collapse_ceiling_shortens_the_stop():
    """B 24.8, C 1.89, E -9.1 (peak slip 0.024; twice past it the curve keeps 0.6 of its
    peak), seeds 0 and 1: without the collapse ceiling DCEE's +400 N m steps took the
    wheel to slip 0.15-0.19 every 0.05-0.1 s; by hand at 0.9.21 1.275 / 1.663 of the
    oracle's distance without it, 1.190 / 1.333 with it (docs/robustness.md, 0.9.21)."""
    ratios = {}
    for ceiling in (None, False):
        for seed in (0, 1):
            m = simulate(make_controller("dcee", collapse_ceiling=ceiling),
                         "24.7775,1.89113,1.30152,-9.11641", 20.0, seed=seed).metrics
            assert m.stopped and m.wheel_lock_longest_s <= 0.1, (ceiling, seed)
            ratios[ceiling, seed] = m.distance_ratio
    assert ratios[None, 0] + ratios[None, 1] < ratios[False, 0] + ratios[False, 1]


@pytest.mark.slow
def test_on_a_broad_world_curve_the_guard_learns_that_the_peak_lies_past_its_release_slip():
    """B 4.3, C 1.47, D 0.36 (peak slip 0.34, past the guard's first release slip of
    0.3), seeds 0 and 1: without the raise the guard released the wheel 127 times in
    seed 0 as DCEE held it near its peak, by hand at 0.9.21 1.280 / 1.189 of the
    oracle's distance; since 0.9.22 two releases that showed no peak raise the release
    slip (docs/robustness.md, 0.9.22).  The releases counted are those begun above
    ``lock_speed``, where the raise acts (below it only a locked wheel is released, down
    to 1 m/s since 0.9.29)."""
    from dcee_abs.control.safety import LockGuard
    out = {}
    for raise_ in (1.5, None):
        for seed in (0, 1):
            guard = LockGuard(release_raise=raise_)
            r = simulate(make_controller("dcee", guard=guard),
                         "4.25441,1.47309,0.356121,-0.792021", 20.0, seed=seed)
            m, s = r.metrics, r.signals
            assert m.stopped and m.wheel_lock_longest_s <= 0.1, (raise_, seed)
            began = np.nonzero(np.diff(s["ctrl_guard_releases"]) > 0)[0] + 1
            out[raise_, seed] = (m.distance_ratio,
                                 int(np.sum(s["U"][began] > guard.lock_speed)))
    for seed in (0, 1):
        assert out[1.5, seed][0] < out[None, seed][0]
        assert out[1.5, seed][1] < 0.25 * out[None, seed][1]


@pytest.mark.slow
def test_a_belief_held_at_the_low_friction_corner_takes_the_wide_prior_and_stops_shorter():
    """B 28.3, C 1.90, D 0.54 (a sharp world curve): at 0.9.22 the belief stayed at the
    low-friction prior's corner (B 40-48, C 1.56, D 0.41-0.45) for the whole stop, 1.33
    of the bound.  With ``edge_widen`` the filter takes the wide prior, and the stop is
    shorter; on snow, whose belief stays inside the first prior's stiffness, nothing
    changes (docs/robustness.md, 0.9.23)."""
    sharp = "28.3172,1.90194,0.541506,-4.19009"
    out = _widened_by("edge_widen", (False, True), (sharp, "snow"))
    assert out[True, sharp][1] is not None and out[False, sharp][1] is None
    assert out[True, sharp][0] < out[False, sharp][0]
    assert out[True, "snow"] == out[False, "snow"]
