"""The compiled elementary functions against numpy, in units in the last place."""

import numpy as np
import pytest
from numba import njit

from dcee_abs._kernels import atan, exp, sincos
from dcee_abs.numerics import KERNEL, refresh_kernel_cache


# Not cached: a cached copy would not notice a change in dcee_abs.numerics.
@njit(**dict(KERNEL, cache=False))
def _map(x, out):
    for i in range(x.size):
        s, c = sincos(x[i])
        out[0, i], out[1, i], out[2, i], out[3, i] = atan(x[i]), s, c, exp(x[i])


def evaluate(x):
    x = np.ascontiguousarray(x, dtype=float)
    out = np.empty((4, x.size))
    _map(x, out)
    return out


def ulps(ours, ref):
    return np.abs(ours - ref) / np.spacing(np.maximum(np.abs(ref), np.finfo(float).tiny))


@pytest.mark.parametrize("half_width", [1e-6, 0.4, 1.0, 2.5, 50.0, 1e8])
def test_atan_within_two_ulp(half_width):
    x = np.random.default_rng(0).uniform(-half_width, half_width, 200_000)
    assert ulps(evaluate(x)[0], np.arctan(x)).max() <= 2.0


def test_atan_special_values_and_symmetry():
    x = np.array([0.0, np.inf, -np.inf, np.nan, np.tan(np.pi / 8), np.tan(3 * np.pi / 8), 1.0])
    a = evaluate(x)[0]
    assert a[0] == 0.0 and a[1] == np.pi / 2 and a[2] == -np.pi / 2 and np.isnan(a[3])
    assert a[4] == pytest.approx(np.pi / 8, rel=4e-16) and a[6] == pytest.approx(np.pi / 4, rel=2e-16)
    y = np.random.default_rng(1).uniform(0, 10, 1000)
    assert np.array_equal(evaluate(-y)[0], -evaluate(y)[0])          # odd, exactly


@pytest.mark.parametrize("half_width", [1e-6, np.pi / 4, np.pi, 10.0, 300.0])
def test_sin_cos_within_one_ulp_of_their_scale(half_width):
    x = np.random.default_rng(2).uniform(-half_width, half_width, 200_000)
    _, s, c, _ = evaluate(x)
    # Absolute error below one ulp of 1 near the zeros, relative elsewhere.
    assert np.abs(s - np.sin(x)).max() <= np.spacing(1.0)
    assert np.abs(c - np.cos(x)).max() <= np.spacing(1.0)
    away = np.abs(np.sin(x)) > 0.1
    assert ulps(s[away], np.sin(x[away])).max(initial=0.0) <= 2.0
    assert np.allclose(s * s + c * c, 1.0, rtol=0, atol=4e-16)


@pytest.mark.parametrize("lo,hi", [(-1e-8, 1e-8), (-1.0, 1.0), (-745.0, 0.0), (0.0, 709.0)])
def test_exp_within_one_ulp(lo, hi):
    x = np.random.default_rng(3).uniform(lo, hi, 200_000)
    ref = np.exp(x)
    ok = x >= -708.0                         # below, ours flushes to 0 (< 3.3e-308)
    assert ulps(evaluate(x)[3][ok], ref[ok]).max() <= 1.0


def test_exp_limits():
    e = evaluate(np.array([0.0, -np.inf, -1000.0, 710.0, np.inf, np.nan, 1.0]))[3]
    assert e[0] == 1.0 and e[1] == 0.0 and e[2] == 0.0 and e[3] == np.inf and e[4] == np.inf
    assert np.isnan(e[5]) and e[6] == pytest.approx(np.e, rel=2e-16)


def test_kernel_caches_are_dropped_when_any_source_changes(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    kernel = pkg / "sub" / "__pycache__" / "b.f-3.py311.nbi"
    kernel.write_bytes(b"index")
    assert refresh_kernel_cache(pkg)                 # no stamp yet: start clean
    assert not kernel.exists()
    kernel.write_bytes(b"index")
    assert not refresh_kernel_cache(pkg)             # nothing changed: caches kept
    assert kernel.exists()
    (pkg / "a.py").write_text("x = 3\n")            # another file than the kernel's
    assert refresh_kernel_cache(pkg)
    assert not kernel.exists()
    assert (pkg / "sub" / "b.py").exists() and (pkg / "a.py").read_text() == "x = 3\n"
