"""Tyre property files: the reader, the load-dependent Magic Formula, the bound."""

import math
from pathlib import Path

import numpy as np
import pytest

from dcee_abs import InputError
from dcee_abs.road.tir import TirSurface, read_tir

FIXTURES = Path(__file__).parents[1] / "fixtures" / "tir"
SEDAN = FIXTURES / "Sedan_Pac02Tire.tir"
MF61 = FIXTURES / "MagicFormula61_Paramerters.tir"


@pytest.fixture(scope="module")
def sedan():
    return read_tir(SEDAN)


def test_reads_the_sedan_file(sedan):
    assert sedan.format == "MF 5.2" and sedan.fnomin == 4850.0
    assert sedan.unloaded_radius == 0.344
    c = sedan.coefficients
    assert (c["PCX1"], c["PDX1"], c["PDX2"], c["PEX4"], c["LFZO"]) == \
        (1.6411, 1.1739, -0.16395, -3.7604e-05, 0.81)


def test_reads_the_mf61_file_with_tabs_and_pressure():
    t = read_tir(MF61)
    assert t.format == "MF 6.1" and t.fnomin == 6752.0 and t.pressure_ratio == 0.0
    assert t.coefficients["PPX3"] == -0.05834908 and t.coefficients["PKX2"] == -27.08501


# Worked by hand from the file (SPEC 14), braking side (sgn(kx) = -1):
# Fz0' = 0.81 * 4850 = 3928.5 N.
# Fz = 3000 N: dfz = -928.5 / 3928.5 = -0.2363498; C = 1.6411;
#   mux = 1.1739 - 0.16395 dfz = 1.2126495;
#   E = (0.46403 + 0.25022 dfz + 0.067842 dfz^2)(1 + 3.7604e-5) = 0.4086649;
#   B = (22.303 + 0.48896 dfz) exp(0.21253 dfz) / (C mux) = 10.602823.
# Fz = 6000 N: dfz = 0.5273005; mux = 1.0874491; E = 0.6148112; B = 14.141036.
# Peak slip (a grid of 1e-6 over [-0.5, 0] of the formula written out): -0.16009, -0.13856.
HAND = {3000.0: (10.602823, 1.6411, 1.2126495, 0.4086649, -0.16009),
        6000.0: (14.141036, 1.6411, 1.0874491, 0.6148112, -0.13856)}


@pytest.mark.parametrize("Fz", HAND)
def test_coefficients_and_peak_slip_at_two_loads_by_hand(sedan, Fz):
    B, C, mux, E, slip = HAND[Fz]
    got = sedan.magic_formula_at(Fz)
    assert got[:4] == pytest.approx((B, C, mux, E), rel=1e-6)
    assert sedan.peak_at(Fz)[0] == pytest.approx(slip, abs=2e-5)


def _fx0_by_hand(kappa, Fz):
    """SPEC 14's formulas, written out again with the sedan's numbers (numpy)."""
    Fz0 = 0.81 * 4850.0
    dfz = (Fz - Fz0) / Fz0
    kx = kappa + (0.0012297 + 0.0004318 * dfz)
    C, mux = 1.6411, 1.1739 - 0.16395 * dfz
    E = np.minimum((0.46403 + 0.25022 * dfz + 0.067842 * dfz ** 2)
                   * (1 - (-3.7604e-05) * np.sign(kx)), 1.0)
    Kx = Fz * (22.303 + 0.48896 * dfz) * np.exp(0.21253 * dfz)
    B = Kx / (C * mux * Fz)
    SVx = Fz * (-8.8098e-06 + 1.862e-05 * dfz)
    return mux * Fz * np.sin(C * np.arctan(B * kx - E * (B * kx - np.arctan(B * kx)))) + SVx


def test_fx0_at_ten_slips_against_an_independent_evaluation(sedan):
    kappa = np.array([-1.0, -0.5, -0.3, -0.2, -0.15, -0.1, -0.05, -0.01, 0.0, 0.05])
    for Fz in (1500.0, 4000.0, 7500.0):
        assert np.allclose(sedan.fx0(kappa, Fz), _fx0_by_hand(kappa, Fz), rtol=1e-12, atol=1e-9)
    assert np.all(sedan.fx0(kappa[:8], 4000.0) < 0)           # braking: negative, as eq. 9


def test_lmux_scales_the_peak_and_load_lowers_it(sedan):
    dry, wet = TirSurface(sedan, 1.0), TirSurface(sedan, 0.6)
    for Fz in (2000.0, 4000.0, 6000.0):
        assert wet.peak_friction_at(Fz) == pytest.approx(0.6 * dry.peak_friction_at(Fz), rel=1e-3)
    assert dry.peak_friction_at(6000.0) < dry.peak_friction_at(3000.0)
    assert dry.peak_friction_at(3000.0) == pytest.approx(sedan.peak_at(3000.0)[1], rel=1e-4)
    assert dry.name == f"tir:{sedan.path}*1"


@pytest.mark.parametrize("text,needle", [
    ("[MODEL]\nFITTYP = 61\n[VERTICAL]\nFNOMIN = 4000\n[LONGITUDINAL_COEFFICIENTS]\n"
     "PCX1 = 1.6\n", "PDX1 is missing"),
    ("[MODEL]\nFITTYP = 99\n[VERTICAL]\nFNOMIN = 4000\n[LONGITUDINAL_COEFFICIENTS]\n", "FITTYP 99"),
    ("[MODEL]\nPROPERTY_FILE_FORMAT = 'FTIRE'\n[LONGITUDINAL_COEFFICIENTS]\nPCX1 = 1\n",
     "unknown tyre model format"),
    ("just some text\nwithout sections\n", "not a tyre property file"),
    ("[UNITS]\nLENGTH = 'meter'\n", "not a tyre property file"),
])
def test_clear_errors(tmp_path, text, needle):
    path = tmp_path / "bad.tir"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        read_tir(path)
    assert needle in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("fnomin", ["0", "-4850"])
def test_nominal_load_must_be_positive(tmp_path, fnomin):
    text = SEDAN.read_text().replace("FNOMIN                   = 4850", f"FNOMIN = {fnomin}")
    path = tmp_path / "t.tir"
    path.write_text(text)
    with pytest.raises(InputError, match="FNOMIN"):
        read_tir(path)


def test_binary_directory_and_missing_files(tmp_path):
    (tmp_path / "b.tir").write_bytes(b"\x00\x01\x02[MODEL]")
    with pytest.raises(InputError, match="binary"):
        read_tir(tmp_path / "b.tir")
    with pytest.raises(InputError, match="directory"):
        read_tir(tmp_path)
    with pytest.raises(InputError, match="cannot be read"):
        read_tir(tmp_path / "none.tir")


LOAD_FREE_DRY = """[MODEL]
PROPERTY_FILE_FORMAT = 'PAC2002'
[VERTICAL]
FNOMIN = 4000
[SCALING_COEFFICIENTS]
LFZO = 1
[LONGITUDINAL_COEFFICIENTS]
PCX1 = 1.4601 $ C of dry
PDX1 = 1.3
PDX2 = 0
PEX1 = -10.3522
PEX2 = 0
PEX3 = 0
PEX4 = 0
PKX1 = 9.49065 $ B C D = 5 * 1.4601 * 1.3
PKX2 = 0
PKX3 = 0
PHX1 = 0
PHX2 = 0
PVX1 = 0
PVX2 = 0
"""


@pytest.fixture(scope="module")
def load_free(tmp_path_factory):
    path = tmp_path_factory.mktemp("tir") / "dry.tir"
    path.write_text(LOAD_FREE_DRY)
    return path


def test_a_load_free_file_is_the_paper_s_dry_road(load_free):
    """No load dependence and no shifts: the .tir tyre is Table 2's dry curve, and the
    plant, the bound and the oracle see the same road."""
    from dcee_abs import DRY, make_controller, simulate
    from dcee_abs.metrics import stopping_bound
    from dcee_abs.road import UniformRoad, parse_road
    from dcee_abs.vehicle import VehicleParams
    road = parse_road(f"tir:{load_free}")
    surface = road.surface
    for Fz in (1000.0, 4000.0, 9000.0):
        assert surface.coefficients_at(Fz) == pytest.approx(DRY.coefficients, rel=1e-12)
        assert surface.peak_at(Fz) == pytest.approx((DRY.optimal_slip, DRY.peak_friction),
                                                     rel=1e-6)
    veh = VehicleParams()
    assert stopping_bound(road, 20.0, 0.5, veh).distance == \
        pytest.approx(stopping_bound(UniformRoad(DRY), 20.0, 0.5, veh).distance, rel=1e-9)
    a = simulate(make_controller("oracle"), road, 10.0, seed=0)
    b = simulate(make_controller("oracle"), "dry", 10.0, seed=0)
    assert a.metrics.stop_distance_m == pytest.approx(b.metrics.stop_distance_m, rel=1e-6)
    assert np.allclose(a["Fx_front"], b["Fx_front"], rtol=1e-6, atol=1e-3)


def test_load_dependent_bound_solves_the_load_and_the_peak_together(sedan):
    from dcee_abs.metrics import surface_decel_bound
    from dcee_abs.vehicle import VehicleParams
    from dcee_abs.vehicle._kernels import quasi_static_tyre_loads
    v = VehicleParams()
    for scale in (1.0, 0.6, 0.25):
        s = TirSurface(sedan, scale)
        a = surface_decel_bound(s, v)
        Fz = quasi_static_tyre_loads(-v.m * a, v.m * v.g, v.lever_front, v.lever_rear, v.h,
                                     0.5 / v.L)[0]
        assert v.m * a == pytest.approx(2 * s.peak_at(Fz)[1] * Fz, rel=1e-8)
        # the peak at the static load would promise more than the loaded tyre gives
        static = v.static_axle_loads[0] / 2
        assert s.peak_at(Fz)[1] < s.peak_at(static)[1]


def test_oracle_holds_the_load_dependent_optimum_without_lock(sedan):
    from dcee_abs import make_controller, simulate
    r = simulate(make_controller("oracle"), f"tir:{SEDAN}*0.6", 12.0, seed=1)
    m = r.metrics
    assert m.stopped and m.wheel_lock_s == 0.0
    assert 1.0 < m.distance_ratio < 1.03
    loaded = r["Fz_front"][200] / 2
    surface = TirSurface(sedan, 0.6)
    assert r["ctrl_kappa_ref"][200] == pytest.approx(surface.optimal_slip_at(loaded), abs=2e-3)


def test_grammar_scales_and_changes(sedan):
    from dcee_abs.road import parse_road
    road = parse_road(f"tir:{SEDAN}*0.6->tir:{SEDAN}*0.25@0.5s")
    assert [s.scale for s in road.surfaces] == [0.6, 0.25] and road.changes == (0.5,)
    assert parse_road(road.name) == road
    with pytest.raises(InputError, match="friction scale"):
        parse_road(f"tir:{SEDAN}*-1")
    with pytest.raises(InputError, match="cannot be read"):
        parse_road("tir:nowhere.tir")
