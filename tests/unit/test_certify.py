"""dcee-abs certify: the laden car, the regulation's arithmetic, the report's JSON."""

import json
import math

import numpy as np
import pytest

from dcee_abs.experiments import certify as cert
from dcee_abs.vehicle import jaguar_xj

VEH = jaguar_xj()


def test_the_laden_car_is_heavier_and_its_load_moves_back():
    v = cert.laden(VEH)
    assert v.m == pytest.approx(VEH.m + cert.LADEN_MASS)
    assert v.L == pytest.approx(VEH.L)                          # the axles stay
    front0, rear0 = VEH.static_axle_loads
    front, rear = v.static_axle_loads
    assert front + rear == pytest.approx(v.m * v.g)
    # the added mass's share on the rear axle: its lever from the front axle over L
    extra_rear = cert.LADEN_MASS * v.g * (VEH.a + cert.LADEN_BEHIND) / VEH.L
    assert rear - rear0 == pytest.approx(extra_rear, rel=1e-9)
    assert v.I_yy > VEH.I_yy


def test_the_time_between_two_speeds_is_interpolated():
    t = np.arange(0.0, 2.0, 0.01)
    U = 20.0 - 5.0 * t                                        # 5 m/s^2
    assert cert._crossing(t, U, 12.5) == pytest.approx(1.5, abs=1e-9)
    assert math.isnan(cert._crossing(t, U, 5.0))              # never reached


def test_k_from_the_regulation_formula():
    """z = 0.566 / t and k_f = z P g / (F_f + h / E z P g), worked by hand."""
    t = 1.0
    results = [((car, s, axle), {"torque": 1000.0, "times": [t, t * 1.01, t * 1.2]})
               for car in cert.CARS for s in (cert.HIGH, cert.LOW) for axle in ("front", "rear")]
    k = cert.k_values(results)[("unladen", cert.HIGH)]
    z = 0.566 / (0.5 * (t + 1.01 * t))                        # the 1.2 run is past 5 %
    zPg = z * VEH.m * VEH.g
    F_f, F_r = VEH.static_axle_loads
    assert k["runs_within_5pct_front"] == 2
    assert k["k_f"] == pytest.approx(zPg / (F_f + VEH.h / VEH.L * zPg), rel=1e-12)
    assert k["k_r"] == pytest.approx(zPg / (F_r - VEH.h / VEH.L * zPg), rel=1e-12)


def test_the_json_has_null_for_what_could_not_be_measured():
    text = cert.dumps({"epsilon": float("nan"), "pass": np.bool_(False), "x": np.float64(1.5),
                       "note": "NaN stays in words"})
    obj = json.loads(text)
    assert obj == {"epsilon": None, "pass": False, "x": 1.5, "note": "NaN stays in words"}


def test_an_unknown_controller_is_one_line_and_exit_2(capsys):
    from dcee_abs.cli import main
    assert main(["certify", "--controller", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0]


@pytest.mark.slow
def test_the_oracle_passes_every_test_and_the_json_says_so(capsys, tmp_path):
    from dcee_abs.cli import main
    status = main(["certify", "--controller", "oracle", "--json", "--out", str(tmp_path)])
    obj = json.loads(capsys.readouterr().out)
    assert status == 0 and obj["pass"] is True
    eps = [t["epsilon"] for t in obj["tests"] if "epsilon" in t]
    assert len(eps) == 4 and min(eps) > 0.95
    assert all(isinstance(t["pass"], bool) for t in obj["tests"])
    assert (tmp_path / "report.md").exists() and (tmp_path / "report.html").exists()
