"""The controller interface, the slip-tracking law and the reference controllers."""

import numpy as np
import pytest

from dcee_abs import CONTROLLERS, Controller, InputError, make_controller
from dcee_abs.control import slip_tracking_torque
from dcee_abs.road import DRY, UniformRoad
from dcee_abs.vehicle import SevenDofPlant, StateIndex as S, jaguar_xj

VEH = jaguar_xj()


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_registered_controllers_follow_the_protocol(name):
    c = make_controller(name)
    assert isinstance(c, Controller)
    assert c.name == name
    assert set(c.diagnostics) <= set(c.diagnostic_fields)


def test_unknown_controller_named_in_error():
    with pytest.raises(InputError, match="'pid'"):
        make_controller("pid")


@pytest.mark.parametrize("kappa_ref", [-0.05, -0.15, -0.3])
def test_slip_law_imposes_first_order_slip_dynamics(kappa_ref):
    """With the law's torque, the plant's own d(kappa)/dt equals -c (kappa - kappa_ref)."""
    plant = SevenDofPlant(VEH, UniformRoad(DRY))
    s = plant.initial_state(20.0)
    for _ in range(30):                           # get some slip and some pitch going
        s = plant.step(0.0, s, 1200.0, 1e-3)
    out = plant.evaluate(0.03, s, 0.0)
    ds = out.dstate
    cp, sp = np.cos(s[S.PHI]), np.sin(s[S.PHI])
    dV = ds[S.U] * cp + ds[S.W] * sp - s[S.Q] * (s[S.U] * sp - s[S.W] * cp)
    u = slip_tracking_torque(out.kappa[0], kappa_ref, out.V[0], dV, out.Fx[0], VEH, c=500.0)
    ds_u = plant.derivative(0.03, s, u)
    # d(kappa)/dt from the plant, by finite differences along the exact trajectory.
    h = 1e-7
    s_h = s + h * ds_u
    k_h = plant.evaluate(0.03, s_h, u).kappa[0]
    dkappa = (k_h - out.kappa[0]) / h
    assert dkappa == pytest.approx(-500.0 * (out.kappa[0] - kappa_ref), rel=2e-3)


@pytest.mark.parametrize("torque", [600.0, 1500.0, 2600.0])
def test_the_slip_rate_is_the_plant_s(torque):
    """``slip_rate`` (eq. 9 differentiated) against the plant's own d(kappa)/dt by
    finite differences, the wheel braked, spinning up or running to lock."""
    from dcee_abs.control.slip_law import slip_rate
    plant = SevenDofPlant(VEH, UniformRoad(DRY))
    s = plant.initial_state(20.0)
    for _ in range(60):
        s = plant.step(0.0, s, 2400.0, 1e-3)      # slip well past the peak
    out = plant.evaluate(0.06, s, torque)
    ds = out.dstate
    cp, sp = np.cos(s[S.PHI]), np.sin(s[S.PHI])
    dV = ds[S.U] * cp + ds[S.W] * sp - s[S.Q] * (s[S.U] * sp - s[S.W] * cp)
    h = 1e-7
    dkappa = (plant.evaluate(0.06, s + h * ds, torque).kappa[0] - out.kappa[0]) / h
    rate = slip_rate(out.kappa[0], ds[S.OMEGA_1], out.V[0], dV, VEH.R)
    assert rate == pytest.approx(dkappa, rel=2e-3, abs=1e-3)


def test_full_brake_gives_the_largest_torque():
    from dcee_abs.control import ControlContext, Measurement
    c = make_controller("none")
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0)))
    assert c.step(Measurement(0, 0.0, np.zeros(3), 0.0)) == VEH.brake_torque_max


def test_oracle_refuses_to_run_blind():
    from dcee_abs.control import ControlContext, Measurement
    c = make_controller("oracle")
    c.reset(ControlContext(VEH, 1e-3, VEH.brake_torque_max, np.random.default_rng(0)))
    with pytest.raises(RuntimeError, match="truth"):
        c.step(Measurement(0, 0.0, np.zeros(3), 0.0))
