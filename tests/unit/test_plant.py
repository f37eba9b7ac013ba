"""Physics of the 7-DOF plant: equilibria, load transfer, lock, energy, signs."""

import math

import numpy as np
import pytest

from dcee_abs.road import DRY, UniformRoad
from dcee_abs.vehicle import SevenDofPlant, StateIndex as S, jaguar_xj

VEH = jaguar_xj()


def run(plant, s, u, seconds, dt=1e-3):
    t = 0.0
    for _ in range(int(round(seconds / dt))):
        s = plant.step(t, s, u, dt)
        t += dt
    return t, s


@pytest.fixture
def plant():
    return SevenDofPlant(VEH, UniformRoad(DRY))


def test_table1_geometry():
    assert VEH.L == pytest.approx(3.03)
    assert VEH.h == pytest.approx(0.4427) and VEH.z_G == pytest.approx(-0.4427)
    front, rear = VEH.static_axle_loads
    assert front + rear == pytest.approx(VEH.m * VEH.g)
    assert front == pytest.approx(VEH.m * VEH.g * 1.575 / 3.03)


def test_at_rest_without_torque_stays_at_rest(plant):
    s0 = plant.initial_state(0.0)
    _, s = run(plant, s0, 0.0, 1.0)
    # Static equilibrium up to the rounding of m g against the four static loads.
    assert np.allclose(s, s0, rtol=0, atol=1e-12)


def test_free_rolling_keeps_speed_and_attitude(plant):
    s0 = plant.initial_state(20.0)
    t, s = run(plant, s0, 0.0, 1.0)
    assert s[S.U] == pytest.approx(20.0, abs=1e-12)
    assert s[S.X] == pytest.approx(20.0 * t, rel=1e-12)
    assert abs(s[S.PHI]) < 1e-12 and abs(s[S.Z]) < 1e-12
    out = plant.evaluate(t, s, 0.0)
    assert np.allclose(out.Fz, np.repeat(np.array(VEH.static_axle_loads) / 2, 2), rtol=1e-12)


def test_braking_pitches_nose_down_and_loads_the_front(plant):
    _, s = run(plant, plant.initial_state(20.0), 1500.0, 0.3)
    out = plant.evaluate(0.3, s, 1500.0)
    front0, rear0 = VEH.static_axle_loads
    assert s[S.PHI] < 0                       # SAE: positive pitch is nose up
    assert out.Fz[:2].sum() > front0 and out.Fz[2:].sum() < rear0
    assert np.all(out.Fx[:2] < 0) and np.all(out.kappa[:2] < 0)
    assert s[S.U] < 20.0


def test_steady_load_transfer_matches_quasi_static(plant):
    """Front axle load -> m g |b| / L + m a h / L under steady deceleration (SPEC 3)."""
    u = 1800.0                                 # below lock on dry: a steady slip
    t, s = run(plant, plant.initial_state(40.0), u, 3.0)
    out = plant.evaluate(t, s, u)
    a = -out.dstate[S.U]
    assert abs(out.dstate[S.Q]) < 1e-2 and abs(s[S.Q]) < 2e-3   # transient has settled
    quasi_static = VEH.m * VEH.g * (-VEH.b) / VEH.L + VEH.m * a * VEH.h / VEH.L
    assert out.Fz[:2].sum() == pytest.approx(quasi_static, rel=0.01)
    # And the wheels: the front ones slip, the rear ones roll (tiny drive slip from spin-down).
    assert -0.2 < out.kappa[0] < -0.02
    assert abs(out.kappa[2]) < 0.01


def test_too_much_torque_locks_the_front_wheels(plant):
    t, s = run(plant, plant.initial_state(20.0), VEH.brake_torque_max, 0.2)
    out = plant.evaluate(t, s, VEH.brake_torque_max)
    assert s[S.U] > 15.0
    # Locked: the brake model lets a stuck wheel creep at under 0.2 m/s.
    assert s[S.OMEGA_1] * VEH.R < 0.2 and s[S.OMEGA_2] * VEH.R < 0.2
    assert out.kappa[0] < -0.985
    assert s[S.OMEGA_1] >= 0.0                # a brake never spins a wheel backwards
    assert abs(out.kappa[2]) < 0.01           # rear wheels unbraked


@pytest.mark.parametrize("u", [1800.0, 3000.0], ids=["slipping", "locked"])
def test_energy_dissipated_equals_energy_lost(plant, u):
    s0 = plant.initial_state(20.0)
    e0 = plant.mechanical_energy(s0)
    t, s = run(plant, s0, u, 1.5)
    lost = e0 - plant.mechanical_energy(s)
    assert lost > 0.5 * e0 * 0.3                       # a real stop, not a trickle
    assert s[S.E_DISS] == pytest.approx(lost, rel=1e-9)


def test_wheel_equation_at_the_first_instant(plant):
    """Eq. (6) with no slip yet: I_w domega/dt = -u exactly; rear wheels unaffected."""
    s0 = plant.initial_state(20.0)
    ds = plant.derivative(0.0, s0, 1000.0)
    assert ds[S.OMEGA_1] == pytest.approx(-1000.0 / VEH.I_w, rel=1e-12)
    assert ds[S.OMEGA_3] == 0.0


def test_rk4_converges_with_fourth_order(plant):
    def final(substep):
        p = SevenDofPlant(VEH, UniformRoad(DRY), substep=substep)
        return run(p, p.initial_state(20.0), 1800.0, 0.2)[1][S.OMEGA_1]
    coarse, fine, finest = final(1e-3 / 2), final(1e-3 / 4), final(1e-3 / 8)
    ratio = abs(coarse - fine) / abs(fine - finest)
    assert 8 < ratio < 32                                 # 2^4 = 16 for RK4


def test_road_positions_front_starts_at_zero_rear_a_wheelbase_behind(plant):
    xf, xr = plant.road_positions(plant.initial_state(20.0))
    assert xf == 0.0 and xr == pytest.approx(-VEH.L)


def test_stiff_wheel_mode_stays_finite_at_low_speed(plant):
    s = plant.initial_state(1.0)
    t, s = run(plant, s, 800.0, 0.3)
    assert np.all(np.isfinite(s)) and s[S.U] < 1.0
    assert math.isfinite(plant.evaluate(t, s, 800.0).kappa[0])


@pytest.mark.parametrize("kind", ["time", "distance"])
def test_a_road_the_kernel_cannot_read_gives_the_same_motion(kind):
    """The compiled RK4 reads our roads as a table; any other road is looked up in
    Python at every stage. Both paths integrate the same derivative."""
    from dcee_abs.road import WET, DistanceSwitchRoad, TimeSwitchRoad
    ours = TimeSwitchRoad(DRY, WET, 0.0105) if kind == "time" else DistanceSwitchRoad(DRY, WET, 0.2)

    class Custom:                                   # same surfaces, unknown type
        def surfaces_at(self, t, x_front, x_rear):
            return ours.surfaces_at(t, x_front, x_rear)

        def surface_sequence(self):
            return ours.surface_sequence()

    fast, slow = SevenDofPlant(VEH, ours), SevenDofPlant(VEH, Custom())
    assert fast._table is not None and slow._table is None
    s1 = s2 = fast.initial_state(20.0)
    for k in range(30):
        s1 = fast.step(k * 1e-3, s1, 1500.0, 1e-3)
        s2 = slow.step(k * 1e-3, s2, 1500.0, 1e-3)
    assert np.allclose(s1, s2, rtol=1e-12, atol=1e-12)
    dry = SevenDofPlant(VEH, UniformRoad(DRY))
    s3 = dry.initial_state(20.0)
    for k in range(30):
        s3 = dry.step(k * 1e-3, s3, 1500.0, 1e-3)
    assert abs(s1[S.OMEGA_1] - s3[S.OMEGA_1]) > 0.1              # the switch happened
