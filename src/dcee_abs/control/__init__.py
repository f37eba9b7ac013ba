"""Control: the controller interface, the slip-tracking law and the controllers."""

from __future__ import annotations

from ..errors import InputError
from .base import ControlContext, Controller, Measurement, TruthSnapshot
from .bisection import BisectionController
from .csp import CSPController
from .dcee import DCEEController
from .reference import FullBrakeController, OracleController
from .rule import RuleBasedABS
from .slip_law import C_SLIP, slip_tracking_torque

#: Controllers by command-line name.
CONTROLLERS: dict[str, type] = {
    OracleController.name: OracleController,
    FullBrakeController.name: FullBrakeController,
    DCEEController.name: DCEEController,
    CSPController.name: CSPController,
    BisectionController.name: BisectionController,
    RuleBasedABS.name: RuleBasedABS,
}


def make_controller(name: str, **settings) -> Controller:
    """A controller by name, with its settings as keyword arguments.

    Raises
    ------
    InputError
        For an unknown name.
    """
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise InputError(f"unknown controller {name!r}: choose from "
                         f"{', '.join(sorted(CONTROLLERS))}") from None
    try:
        return cls(**settings)
    except TypeError as exc:
        raise InputError(f"controller {name!r}: {exc}") from None
    except ValueError as exc:
        raise InputError(f"controller {name!r}: {exc}") from None


__all__ = ["DCEEController", "CSPController", "BisectionController", "Controller", "ControlContext", "Measurement", "TruthSnapshot", "OracleController",
           "FullBrakeController", "RuleBasedABS", "slip_tracking_torque", "C_SLIP", "CONTROLLERS",
           "make_controller"]
