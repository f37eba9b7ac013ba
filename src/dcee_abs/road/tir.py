"""Tyres from Magic Formula property files (``.tir``): the reader and the tyre.

Reads MF 5.2 / PAC2002 and MF 6.1 / 6.2 property files (SPEC 14): ``[SECTION]``
headers, ``KEY = value`` lines with ``$`` comments, quoted strings, ``!`` and
``$`` comment lines, and tables (``[SHAPE]``) that are skipped.  The format is
told by ``FITTYP`` (5, 6, 21, 52: MF 5.2; 61: MF 6.1; 62: MF 6.2) or, without
it, by ``PROPERTY_FILE_FORMAT`` (``PAC2002``, ``MF_05``, ``MF5.2``, ...).

Only the pure longitudinal force is used (Pacejka, *Tire and Vehicle Dynamics*,
2012, eqs. 4.E9-4.E18; camber 0), at each tyre's own load ``F_z``::

    Fz0' = LFZO FNOMIN,  dfz = (Fz - Fz0') / Fz0',  dpi = (p - p0) / p0 (MF 6.x)
    SHx  = (PHX1 + PHX2 dfz) LHX,  kx = kappa + SHx
    Cx   = PCX1 LCX
    mux  = (PDX1 + PDX2 dfz) (1 + PPX3 dpi + PPX4 dpi^2) LMUX,  Dx = mux Fz
    Ex   = (PEX1 + PEX2 dfz + PEX3 dfz^2) (1 - PEX4 sgn(kx)) LEX,  at most 1
    Kx   = Fz (PKX1 + PKX2 dfz) exp(PKX3 dfz) (1 + PPX1 dpi + PPX2 dpi^2) LKX
    Bx   = Kx / (Cx Dx)
    SVx  = Fz (PVX1 + PVX2 dfz) LVX LMUX
    Fx0  = Dx sin(Cx atan(Bx kx - Ex (Bx kx - atan(Bx kx)))) + SVx

So the four numbers of the paper's Magic Formula (eq. 8) become functions of
the load: ``B = Bx``, ``C = Cx``, ``D = mux``, ``E = Ex`` (braking side).

Sign convention.  The ISO 8855 / TYDEX longitudinal slip of a ``.tir`` file,
``kappa = -(V_x - Omega R_e) / |V_x|``, is eq. (9)'s ``(omega R - U) / U``: both
are negative under braking, and ``Fx0`` is then negative (a braking force,
along the wheel's heading), as this package's ``F_x``.  No sign is flipped.

The car's rolling radius stays the one of :class:`~dcee_abs.vehicle.VehicleParams`
(the file's ``UNLOADED_RADIUS`` is reported, not used), so that a ``.tir`` tyre
changes only the friction curve of the car it is fitted to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import InputError
from . import _kernels as kernels

#: The longitudinal coefficients a file must have.
LONGITUDINAL = ("PCX1", "PDX1", "PDX2", "PEX1", "PEX2", "PEX3", "PEX4", "PKX1", "PKX2", "PKX3",
                "PHX1", "PHX2", "PVX1", "PVX2")
#: Scaling coefficients used here; 1 when a file leaves one out.
SCALING = ("LFZO", "LCX", "LMUX", "LEX", "LKX", "LHX", "LVX")
#: MF 6.x pressure coefficients; 0 when left out.
PRESSURE = ("PPX1", "PPX2", "PPX3", "PPX4")
_FITTYP = {5: "MF 5.2", 6: "MF 5.2", 21: "MF 5.2", 52: "MF 5.2", 61: "MF 6.1", 62: "MF 6.2"}
_FORMATS = {"PAC2002": "MF 5.2", "MF_05": "MF 5.2", "MF5.2": "MF 5.2", "MF52": "MF 5.2",
            "PAC2002_MF52": "MF 5.2", "MF_61": "MF 6.1", "MF6.1": "MF 6.1", "MF61": "MF 6.1",
            "MF_62": "MF 6.2", "MF6.2": "MF 6.2", "MF62": "MF 6.2"}


def _value(text: str):
    """A number, or a quoted string without its quotes."""
    text = text.strip()
    if text[:1] in "'\"":
        return text.strip("'\"")
    try:
        return float(text)
    except ValueError:
        return text


def parse_tir(text: str, name: str = "<text>") -> dict[str, dict[str, object]]:
    """The sections of a property file: ``{SECTION: {KEY: value}}`` (keys upper case).

    Raises
    ------
    InputError
        When the text has no ``[SECTION]`` with ``KEY = value`` lines at all.
    """
    sections: dict[str, dict[str, object]] = {}
    current = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line[0] in "$!":
            continue
        if line.startswith("["):
            current = line[1:line.index("]")].strip().upper() if "]" in line else None
            if current is not None:
                sections.setdefault(current, {})
            continue
        if current is None or "=" not in line or line.startswith("{"):
            continue                         # a table row, a table header, or stray text
        key, _, rest = line.partition("=")
        rest = rest.split("$", 1)[0]
        if not key.strip():
            continue
        sections[current][key.strip().upper()] = _value(rest)
    if not any(sections.values()):
        raise InputError(f"{name} is not a tyre property file: no [SECTION] with "
                         "KEY = value lines")
    return sections


def _format_of(sections, name) -> str:
    model = sections.get("MODEL", {})
    fittyp = model.get("FITTYP")
    if isinstance(fittyp, float):
        if int(fittyp) in _FITTYP and fittyp == int(fittyp):
            return _FITTYP[int(fittyp)]
        raise InputError(f"{name}: FITTYP {fittyp:g} is not a Magic Formula version this "
                         f"reader knows ({', '.join(str(k) for k in sorted(_FITTYP))})")
    fmt = model.get("PROPERTY_FILE_FORMAT")
    if isinstance(fmt, str) and fmt.upper() in _FORMATS:
        return _FORMATS[fmt.upper()]
    raise InputError(f"{name}: unknown tyre model format (FITTYP {fittyp!r}, "
                     f"PROPERTY_FILE_FORMAT {fmt!r}); this reader knows MF 5.2 / PAC2002 and "
                     "MF 6.1 / 6.2")


def _number(sections, section, key, name, default=None) -> float:
    value = sections.get(section, {}).get(key, default)
    if value is None:
        raise InputError(f"{name}: [{section}] {key} is missing")
    if not isinstance(value, float) or not math.isfinite(value):
        raise InputError(f"{name}: [{section}] {key} = {value!r} is not a finite number")
    return value


@dataclass(frozen=True)
class TirTyre:
    """The pure longitudinal Magic Formula of a property file (module doc).

    Build one with :func:`read_tir`; :meth:`scaled` gives the same tyre on a
    road of other grip (``LMUX`` times a factor).

    Attributes
    ----------
    path : str
        The file, as it was named when read.
    format : str
        ``"MF 5.2"``, ``"MF 6.1"`` or ``"MF 6.2"``.
    fnomin : float
        Nominal load ``FNOMIN`` [N].
    unloaded_radius : float or None
        ``UNLOADED_RADIUS`` [m] (reported; the car's rolling radius is used).
    coefficients : dict of str to float
        Every coefficient used (longitudinal, scaling, pressure), by its file name.
    pressure_ratio : float
        ``dpi = (INFLPRES - NOMPRES) / NOMPRES`` [-] (0 for MF 5.2).
    """

    path: str
    format: str
    fnomin: float
    unloaded_radius: float | None
    coefficients: dict = field(hash=False, compare=True)
    pressure_ratio: float = 0.0

    def scaled(self, factor: float) -> "TirTyre":
        """The same tyre with ``LMUX`` multiplied by ``factor`` > 0 (a road of other grip)."""
        if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
            raise InputError(f"friction scale {factor!r} must be a finite number > 0")
        c = dict(self.coefficients)
        c["LMUX"] = c["LMUX"] * factor
        return replace(self, coefficients=c)

    @property
    def name(self) -> str:
        """The file's name without its folder."""
        return Path(self.path).name

    @cached_property
    def packed(self) -> np.ndarray:
        """The constants of the compiled force (``road._kernels``, ``Q_*`` indices)."""
        c, dpi = self.coefficients, self.pressure_ratio
        q = np.zeros(kernels.N_Q)
        q[kernels.Q_FZ0] = c["LFZO"] * self.fnomin
        q[kernels.Q_CX] = c["PCX1"] * c["LCX"]
        q[kernels.Q_PDX1], q[kernels.Q_PDX2] = c["PDX1"], c["PDX2"]
        q[kernels.Q_MU_SCALE] = (1.0 + c["PPX3"] * dpi + c["PPX4"] * dpi ** 2) * c["LMUX"]
        q[kernels.Q_PEX1], q[kernels.Q_PEX2] = c["PEX1"], c["PEX2"]
        q[kernels.Q_PEX3], q[kernels.Q_PEX4] = c["PEX3"], c["PEX4"]
        q[kernels.Q_LEX] = c["LEX"]
        q[kernels.Q_PKX1], q[kernels.Q_PKX2], q[kernels.Q_PKX3] = c["PKX1"], c["PKX2"], c["PKX3"]
        q[kernels.Q_K_SCALE] = (1.0 + c["PPX1"] * dpi + c["PPX2"] * dpi ** 2) * c["LKX"]
        q[kernels.Q_PHX1], q[kernels.Q_PHX2], q[kernels.Q_LHX] = c["PHX1"], c["PHX2"], c["LHX"]
        q[kernels.Q_PVX1], q[kernels.Q_PVX2] = c["PVX1"], c["PVX2"]
        q[kernels.Q_SV_SCALE] = c["LVX"] * c["LMUX"]
        return q

    def fx0(self, kappa, Fz) -> np.ndarray:
        """Pure longitudinal force ``Fx0`` [N] at slip ``kappa`` [-] and load ``Fz`` [N]
        (broadcast; negative under braking)."""
        k, f = np.broadcast_arrays(np.asarray(kappa, dtype=float), np.asarray(Fz, dtype=float))
        out = np.empty(k.shape)
        flat = out.reshape(-1)
        kernels.pacejka_fx0_array(np.ascontiguousarray(k, dtype=float).reshape(-1),
                                  np.ascontiguousarray(f, dtype=float).reshape(-1),
                                  self.packed, flat)
        return flat.reshape(k.shape) if k.shape else float(flat[0])

    def magic_formula_at(self, Fz: float) -> tuple[float, float, float, float, float, float]:
        """``(B, C, D, E, SHx, SVx / Fz)`` at load ``Fz`` [N], braking side (``kx < 0``):
        the paper's four coefficients of this tyre at that load and its two shifts."""
        _, B, C, D, E, SHx, sv = kernels.pacejka_coefficients_of(-1.0, float(Fz), self.packed)
        return float(B), float(C), float(D), float(E), float(SHx), float(sv)

    def peak_at(self, Fz: float) -> tuple[float, float]:
        """``(slip, friction)`` of the largest braking force at load ``Fz`` [N]: the slip
        (negative) and ``-Fx0 / Fz`` there (positive)."""
        from scipy.optimize import minimize_scalar
        grid = np.linspace(-1.0, 0.0, 2001)
        fx = self.fx0(grid, Fz)
        i = int(np.argmin(fx))
        if i == 0:
            return -1.0, float(-fx[0] / Fz)
        lo, hi = grid[i - 1], grid[min(i + 1, grid.size - 1)]
        res = minimize_scalar(lambda k: float(self.fx0(k, Fz)), bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-9})
        return float(res.x), float(-res.fun / Fz)


def read_tir(path) -> TirTyre:
    """A :class:`TirTyre` from a ``.tir`` property file.

    Raises
    ------
    InputError
        Naming the file and what is wrong: unreadable, not a property file,
        unknown format, a missing or non-numeric longitudinal coefficient, a
        nominal load that is not positive.
    """
    path = Path(path)
    name = str(path)
    try:
        raw = path.read_bytes()
    except IsADirectoryError:
        raise InputError(f"tyre file {name!r} is a directory") from None
    except OSError as exc:
        raise InputError(f"tyre file {name!r} cannot be read: {exc.strerror or exc}") from None
    if b"\x00" in raw:
        raise InputError(f"{name} is not a tyre property file (binary)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    sections = parse_tir(text, name)
    if "LONGITUDINAL_COEFFICIENTS" not in sections:
        if "MODEL" not in sections:
            raise InputError(f"{name} is not a tyre property file: no [MODEL] and no "
                             "[LONGITUDINAL_COEFFICIENTS]")
        raise InputError(f"{name}: [LONGITUDINAL_COEFFICIENTS] is missing")
    fmt = _format_of(sections, name)
    fnomin = _number(sections, "VERTICAL", "FNOMIN", name)
    if not fnomin > 0:
        raise InputError(f"{name}: [VERTICAL] FNOMIN = {fnomin:g} N must be > 0")
    c = {k: _number(sections, "LONGITUDINAL_COEFFICIENTS", k, name) for k in LONGITUDINAL}
    c.update({k: _number(sections, "SCALING_COEFFICIENTS", k, name, 1.0) for k in SCALING})
    c.update({k: _number(sections, "LONGITUDINAL_COEFFICIENTS", k, name, 0.0)
              for k in PRESSURE})
    if not c["LFZO"] > 0:
        raise InputError(f"{name}: [SCALING_COEFFICIENTS] LFZO = {c['LFZO']:g} must be > 0")
    dpi = 0.0
    if fmt != "MF 5.2":
        ops = sections.get("OPERATING_CONDITIONS", {})
        p0 = ops.get("NOMPRES")
        p = ops.get("INFLPRES", p0)
        if isinstance(p0, float) and isinstance(p, float) and p0 > 0:
            dpi = (p - p0) / p0
    radius = sections.get("DIMENSION", {}).get("UNLOADED_RADIUS")
    return TirTyre(path=name, format=fmt, fnomin=fnomin,
                   unloaded_radius=radius if isinstance(radius, float) else None,
                   coefficients=c, pressure_ratio=dpi)


#: Loads of a surface's peak table, in units of the tyre's nominal load ``LFZO FNOMIN``.
PEAK_TABLE_LOADS = np.linspace(0.05, 4.0, 80)


@dataclass(frozen=True)
class TirSurface:
    """A road surface made of a ``.tir`` tyre and a friction scale.

    The tyre's ``LMUX`` times ``scale`` sets the grip (1: the road the file was
    measured on; 0.6 is a common stand-in for wet).  Unlike a
    :class:`~dcee_abs.road.surfaces.Surface`, its curve depends on each tyre's
    load, so the load-free properties (:attr:`peak_friction`,
    :attr:`optimal_slip`, :meth:`mu`) are those at the nominal load
    ``LFZO FNOMIN``, and the ``*_at(Fz)`` methods give them at any load.

    Parameters
    ----------
    tyre : TirTyre
    scale : float
        Multiplies ``LMUX`` (> 0).
    name : str, optional
        Label; by default ``tir:<file>*<scale>``, the road grammar's text.
    """

    tyre: TirTyre
    scale: float = 1.0
    name: str = ""

    #: The curve depends on the tyre's load.
    load_dependent = True

    def __post_init__(self):
        scaled = self.tyre.scaled(self.scale)            # validates the scale
        object.__setattr__(self, "_scaled", scaled)
        if not self.name:
            object.__setattr__(self, "name", f"tir:{self.tyre.path}*{self.scale:g}")

    @property
    def nominal_load(self) -> float:
        """``LFZO FNOMIN`` [N]."""
        return float(self._scaled.packed[kernels.Q_FZ0])

    def fx0(self, kappa, Fz) -> np.ndarray:
        """Pure longitudinal force [N] on this road (see :meth:`TirTyre.fx0`)."""
        return self._scaled.fx0(kappa, Fz)

    def coefficients_at(self, Fz: float) -> tuple[float, float, float, float]:
        """``(B, C, D, E)`` of eq. (8) at load ``Fz`` [N], braking side."""
        return self._scaled.magic_formula_at(Fz)[:4]

    def peak_at(self, Fz: float) -> tuple[float, float]:
        """``(optimal slip, peak friction)`` at load ``Fz`` [N], computed exactly."""
        return self._scaled.peak_at(Fz)

    @cached_property
    def _peak_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        loads = PEAK_TABLE_LOADS * self.nominal_load
        peaks = np.array([self.peak_at(f) for f in loads])
        return loads, peaks[:, 0], peaks[:, 1]

    def peak_friction_at(self, Fz: float) -> float:
        """Largest braking friction ``-Fx0 / Fz`` at load ``Fz`` [N] (interpolated in a
        table of 80 loads from 0.05 to 4 nominal loads)."""
        loads, _, mu = self._peak_table
        return float(np.interp(Fz, loads, mu))

    def optimal_slip_at(self, Fz: float) -> float:
        """Slip of the largest braking force at load ``Fz`` [N] (negative; the same table)."""
        loads, slip, _ = self._peak_table
        return float(np.interp(Fz, loads, slip))

    @property
    def peak_friction(self) -> float:
        """Peak braking friction at the nominal load [-]."""
        return self.peak_friction_at(self.nominal_load)

    @property
    def optimal_slip(self) -> float:
        """Slip of the peak at the nominal load [-]."""
        return self.optimal_slip_at(self.nominal_load)

    @property
    def coefficients(self) -> tuple[float, float, float, float]:
        """``(B, C, D, E)`` at the nominal load."""
        return self.coefficients_at(self.nominal_load)

    def mu(self, kappa):
        """``Fx0 / Fz`` at slip ``kappa`` and the nominal load [-]."""
        return self.fx0(kappa, self.nominal_load) / self.nominal_load

    def tyre_row(self) -> np.ndarray:
        """The surface as a row of a road table for the compiled plant."""
        row = np.zeros(kernels.ROW_SIZE)
        row[kernels.ROW_KIND] = kernels.PACEJKA
        row[kernels.ROW_DATA:] = self._scaled.packed
        return row


def tyre_table(surface: TirSurface, loads=None) -> list[dict]:
    """``B, C, D, E``, peak slip and peak friction of ``surface`` at each load [N]
    (default: 0.25 to 2.5 nominal loads in ten steps), as an engineer reads a tyre file."""
    if loads is None:
        loads = surface.nominal_load * np.linspace(0.25, 2.5, 10)
    rows = []
    for Fz in loads:
        B, C, D, E = surface.coefficients_at(float(Fz))
        slip, mu = surface.peak_at(float(Fz))
        rows.append({"Fz_N": float(Fz), "B": B, "C": C, "D": D, "E": E,
                     "peak_slip": slip, "peak_friction": mu})
    return rows
