"""Four-wheel braking (SPEC 13): the plant's rear brakes, the four-wheel bound, the
environment's torque pairs, and the controllers that brake all four wheels."""

import numpy as np
import pytest

from dcee_abs import make_controller, simulate
from dcee_abs.env import BrakingEnv, torque_pair
from dcee_abs.errors import InputError
from dcee_abs.metrics import decel_bound, stopping_bound, surface_decel_bound
from dcee_abs.road import DRY, SNOW, WET, UniformRoad, parse_road
from dcee_abs.vehicle import SevenDofPlant, StateIndex as S, jaguar_xj

VEH = jaguar_xj()


def run(plant, s, u, u_rear, seconds, dt=1e-3):
    t = 0.0
    for _ in range(int(round(seconds / dt))):
        s = plant.step(t, s, u, dt, u_rear)
        t += dt
    return t, s


def test_the_rear_brake_acts_on_the_rear_wheels_only_and_by_eq_6():
    plant = SevenDofPlant(VEH, UniformRoad(DRY))
    s0 = plant.initial_state(20.0)
    ds = plant.derivative(0.0, s0, 0.0, 700.0)
    assert ds[S.OMEGA_3] == pytest.approx(-700.0 / VEH.I_w, rel=1e-12)
    assert ds[S.OMEGA_4] == ds[S.OMEGA_3] and ds[S.OMEGA_1] == 0.0
    # Without a rear torque the motion is the paper's, to the bit.
    a = run(plant, s0, 1500.0, 0.0, 0.2)[1]
    b = np.array(s0)
    for k in range(200):
        b = plant.step(k * 1e-3, b, 1500.0, 1e-3)
    assert np.array_equal(a, b)


def test_energy_dissipated_equals_energy_lost_with_all_brakes():
    plant = SevenDofPlant(VEH, UniformRoad(WET))
    s0 = plant.initial_state(20.0)
    e0 = plant.mechanical_energy(s0)
    _, s = run(plant, s0, 1200.0, 600.0, 1.0)
    lost = e0 - plant.mechanical_energy(s)
    assert lost > 0.3 * e0
    assert s[S.E_DISS] == pytest.approx(lost, rel=1e-9)


def test_steady_four_wheel_braking_unloads_the_rear_as_the_quasi_static_law():
    """Both axles braked below their peaks: the axle loads are the quasi-static ones
    of the deceleration, the rear wheels slip, and m a = sum of the tyre forces."""
    plant = SevenDofPlant(VEH, UniformRoad(DRY))
    t, s = run(plant, plant.initial_state(40.0), 1500.0, 700.0, 3.0)
    out = plant.evaluate(t, s, 1500.0, 700.0)
    a = -out.dstate[S.U]
    front = VEH.m * VEH.g * (-VEH.b) / VEH.L + VEH.m * a * VEH.h / VEH.L   # (as front-only)
    rear = VEH.m * VEH.g - front
    # within 1 % of the weight (the 2 degrees of dive move the loads by about 0.35 % of
    # it from the quasi-static law, as with front-only braking)
    assert abs(out.Fz[2:].sum() - rear) < 0.01 * VEH.m * VEH.g
    assert out.Fz[2:].sum() < VEH.static_axle_loads[1] - 0.5 * VEH.m * a * VEH.h / VEH.L
    assert out.kappa[2] < -0.005
    assert VEH.m * a == pytest.approx(-out.Fx.sum(), rel=0.01)


def test_the_four_wheel_bound_is_mu_g_and_beats_the_front_only_one():
    for surface in (DRY, WET, SNOW):
        mu = surface.peak_friction
        assert decel_bound(mu, VEH, "all") == pytest.approx(mu * VEH.g, rel=1e-12)
        assert decel_bound(mu, VEH, "all") > decel_bound(mu, VEH, "front")
        assert surface_decel_bound(surface, VEH, "all") == decel_bound(mu, VEH, "all")
    b = stopping_bound(parse_road("dry"), 20.0, 0.5, VEH, "all")
    a = DRY.peak_friction * VEH.g
    assert b.distance == pytest.approx((20.0 ** 2 - 0.5 ** 2) / (2 * a), rel=1e-12)
    with pytest.raises(InputError, match="brakes 'rear'"):
        decel_bound(0.8, VEH, "rear")


def test_a_load_dependent_tyre_has_its_four_wheel_bound_solved():
    """A .tir tyre: m a = sum over the axles of 2 mu*(F_z) F_z at their own loads."""
    from pathlib import Path
    from dcee_abs.road.tir import TirSurface, read_tir
    from dcee_abs.vehicle._kernels import quasi_static_tyre_loads
    surface = TirSurface(read_tir(Path(__file__).parents[1] / "fixtures" / "tir"
                                  / "Sedan_Pac02Tire.tir"))
    a = surface_decel_bound(surface, VEH, "all")
    Fzf, Fzr = quasi_static_tyre_loads(-VEH.m * a, VEH.m * VEH.g, VEH.lever_front,
                                       VEH.lever_rear, VEH.h, 0.5 / VEH.L)
    offered = 2 * surface.peak_at(Fzf)[1] * Fzf + 2 * surface.peak_at(Fzr)[1] * Fzr
    assert offered == pytest.approx(VEH.m * a, rel=1e-8)
    assert a > surface_decel_bound(surface, VEH, "front")


def test_torque_pairs_and_the_errors_of_a_rear_torque_on_a_front_only_car():
    assert torque_pair(1000.0) == (1000.0, 0.0)
    assert torque_pair((1000.0, 400.0)) == (1000.0, 400.0)
    with pytest.raises(ValueError, match="pair of them"):
        torque_pair((1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="not a finite"):
        torque_pair((1.0, float("nan")))
    env = BrakingEnv("dry", 20.0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="front wheels only"):
        env.step((1000.0, 300.0))
    env = BrakingEnv("dry", 20.0, brakes="all")
    env.reset(seed=0)
    env.step((1000.0, 300.0))
    assert env.u_prev == 1000.0 and env.u_prev_rear == 300.0
    with pytest.raises(InputError, match="brakes"):
        BrakingEnv("dry", 20.0, brakes="four")


@pytest.mark.parametrize("road", ["dry", "snow", "dry->wet@0.5s"])
def test_the_four_wheel_oracle_stops_at_the_four_wheel_bound(road):
    r = simulate(make_controller("oracle"), road, 20.0, seed=0, brakes="all")
    assert r.metrics.stopped and r.metrics.wheel_lock_longest_s == 0.0
    assert 0.99 < r.metrics.distance_ratio < 1.01
    assert r.signals["brake_torque_rear"].max() > 0.0
    front_only = simulate(make_controller("oracle"), road, 20.0, seed=0)
    assert r.metrics.stop_distance_m < 0.8 * front_only.metrics.stop_distance_m


def test_no_abs_on_four_wheels_locks_the_rear_too():
    r = simulate(make_controller("none"), "dry", 20.0, seed=0, brakes="all")
    assert r.metrics.wheel_lock_longest_s > 1.0
    assert np.abs(r.signals["kappa_rear"]).max() > 0.9


@pytest.mark.parametrize("road", ["dry", "snow"])
def test_the_rule_based_abs_brakes_both_axles_without_lock(road):
    r = simulate(make_controller("rule"), road, 20.0, seed=0, brakes="all",
                 actuator="hydraulic")
    m = r.metrics
    assert m.stopped and m.wheel_lock_longest_s < 0.1
    assert r.signals["brake_torque_rear"].mean() > 0.2 * r.signals["brake_torque"].mean()
    assert r.settings["fault_handling"]["declared_at_s"] is None     # no false alarm
    assert m.distance_ratio < 1.5


def test_a_front_only_controller_on_a_four_wheel_car_brakes_the_front_only():
    r = simulate(make_controller("csp"), "dry", 20.0, seed=0, brakes="all")
    assert r.signals["brake_torque_rear"].max() == 0.0
    assert r.metrics.stopped and r.settings["brakes"] == "all"


def test_the_rule_based_abs_on_four_wheels_needs_a_body_speed_sensor():
    from dcee_abs import SpeedSensors
    with pytest.raises(InputError, match="body-speed sensor"):
        simulate(make_controller("rule"), "dry", 20.0, seed=0, brakes="all",
                 sensors=SpeedSensors(body_speed=False))


def test_dcee_on_four_wheels_brakes_the_rear_with_its_filter_told_and_never_locks():
    r = simulate(make_controller("dcee", particles=500), "wet", 12.0, seed=1, brakes="all")
    m = r.metrics
    assert m.stopped and m.wheel_lock_longest_s < 0.1
    rear, front = r.signals["brake_torque_rear"], r.signals["brake_torque"]
    assert 0.2 * front.mean() < rear.mean() < front.mean()      # a lighter rear axle
    # the filter follows the braked rear wheel (it is told the rear torque)
    err = np.abs(r.signals["est_omega_r"] - r.signals["omega_rear"])
    assert np.median(err) < 1.0
    assert m.distance_ratio < 1.3


def test_dcee_with_all_brakes_needs_a_body_speed_sensor():
    from dcee_abs import SpeedSensors
    with pytest.raises(InputError, match="body-speed sensor"):
        simulate(make_controller("dcee", particles=100), "dry", 10.0, seed=0, brakes="all",
                 sensors=SpeedSensors(body_speed=False))


def test_the_fallback_brakes_both_axles_when_the_front_wheel_speed_is_lost():
    from dcee_abs.faults import FaultySensors
    from dcee_abs import SpeedSensors
    r = simulate(make_controller("rule"), "dry", 20.0, seed=0, brakes="all",
                 sensors=FaultySensors(SpeedSensors(), ["zero:omega_f@0.5"]))
    s = r.signals
    fallback = s["ctrl_fallback"] > 0
    assert fallback.any() and r.metrics.stopped
    assert s["torque_rear"][fallback].min() > 0.0 and s["torque"][fallback].min() > 0.0
