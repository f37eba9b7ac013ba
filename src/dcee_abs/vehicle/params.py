"""Vehicle parameters as a frozen dataclass with units; the defaults are the paper's
Table 1 (:data:`dcee_abs.paper.TABLE_1`)."""

from __future__ import annotations

from dataclasses import dataclass, fields

from ..errors import InputError
from ..paper import TABLE_1


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body, suspension and wheel parameters of a two-axle car.

    Axes follow SAE J670 (x forward, z down) with the body origin O on the ground
    plane below the centre of gravity at static equilibrium.  ``a`` and ``b``
    are the signed x-coordinates of the front and rear axle (``b < 0``), as in
    the paper; ``z_G = -h``.

    Parameters
    ----------
    m : float
        Total mass [kg].
    I_yy : float
        Pitch inertia of the body about its centre of gravity [kg m^2] (the paper
        prints kg/m^3).
    a : float
        x of the front axle from the centre of gravity [m], > 0.
    b : float
        x of the rear axle from the centre of gravity [m], < 0.
    h : float
        Height of the centre of gravity above the ground [m] (``z_G = -h``).
    x_G : float
        x of the centre of gravity from O [m].
    k_f, k_r : float
        Suspension stiffness per corner, front and rear [N/m].
    c_f, c_r : float
        Suspension damping per corner, front and rear [N s/m] (the paper prints
        N/m^2).
    R : float
        Rolling radius [m].
    I_w : float
        Spin inertia of one wheel [kg m^2] (the paper prints kg/m^3).
    g : float
        Gravitational acceleration [m/s^2].
    brake_torque_max : float
        Largest brake torque one front wheel can take [N m].
    """

    m: float = TABLE_1["m"][0]
    I_yy: float = TABLE_1["I_yy"][0]
    a: float = TABLE_1["a"][0]
    b: float = TABLE_1["b"][0]
    h: float = TABLE_1["h"][0]
    x_G: float = TABLE_1["x_G"][0]
    k_f: float = TABLE_1["k_f"][0]
    k_r: float = TABLE_1["k_r"][0]
    c_f: float = TABLE_1["c_f"][0]
    c_r: float = TABLE_1["c_r"][0]
    R: float = TABLE_1["R"][0]
    I_w: float = TABLE_1["I_w"][0]
    g: float = TABLE_1["g"][0]
    brake_torque_max: float = 3000.0            # ours, not the paper's (docs/decisions.md)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or value != value:
                raise InputError(f"vehicle parameter {f.name}={value!r} is not a number")
        positive = ("m", "I_yy", "a", "h", "k_f", "k_r", "R", "I_w", "g", "brake_torque_max")
        for name in positive:
            if getattr(self, name) <= 0:
                raise InputError(f"vehicle parameter {name}={getattr(self, name)!r} must be > 0")
        if self.b >= 0:
            raise InputError(f"vehicle parameter b={self.b!r} must be < 0 (rear axle behind the CG)")
        if self.c_f < 0 or self.c_r < 0:
            raise InputError("vehicle damping must be >= 0")

    @property
    def L(self) -> float:
        """Wheelbase ``a + |b|`` [m]."""
        return self.a - self.b

    @property
    def z_G(self) -> float:
        """z of the centre of gravity from O [m] (negative: above the ground)."""
        return -self.h

    @property
    def lever_front(self) -> float:
        """``x_G - b`` [m]: the centre of gravity ahead of the rear axle, the front axle's
        lever in the static and quasi-static loads."""
        return self.x_G - self.b

    @property
    def lever_rear(self) -> float:
        """``a - x_G`` [m]: the front axle ahead of the centre of gravity, the rear
        axle's lever."""
        return self.a - self.x_G

    @property
    def static_axle_loads(self) -> tuple[float, float]:
        """Static normal load on the front and the rear axle [N]."""
        w = self.m * self.g
        return w * (self.x_G - self.b) / self.L, w * (self.a - self.x_G) / self.L


def jaguar_xj() -> VehicleParams:
    """The paper's vehicle (Table 1), a Jaguar XJ."""
    return VehicleParams()
