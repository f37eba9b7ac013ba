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


def _in_lanes(x, lanes):
    """``sum(x)`` in the documented lane order, in Python floats."""
    m = len(x) - len(x) % lanes
    acc = [0.0] * lanes
    for i in range(m):
        acc[i % lanes] += float(x[i])
    total = 0.0
    for a in acc:
        total += a
    for v in x[m:]:
        total += float(v)
    return total


@pytest.mark.parametrize("n", [5, 32, 2000, 2013])
def test_lane_sums_add_in_the_order_they_document(n):
    """Their order is written in the code, not chosen by the compiler for the CPU's vector
    width: summands of very different size make every other order round differently,
    and the kernels give the documented order's sum to the bit (the products are exact:
    one times one times b)."""
    from dcee_abs.estimation._kernels import SUM_LANES, lane_sum_of_products
    rng = np.random.default_rng(n)
    b = rng.standard_normal(n) * 10.0 ** rng.integers(-8, 9, n)
    ones = np.ones(n)
    want = _in_lanes(b, SUM_LANES)
    assert lane_sum_of_products(ones, ones, b) == want
    assert lane_sum_of_products(b, ones, ones) == want
    if n >= 2000:          # (the test can fail: a plain order rounds otherwise here)
        assert _in_lanes(b, 1) != want and _in_lanes(b, 8) != want


_SAME_RUN = ("from dcee_abs import simulate; from dcee_abs.control.dcee import DCEEController; "
             "r = simulate(DCEEController(), 'dry->wet@0.3s', 8.0, seed=3, actuator='hydraulic'); "
             "print(repr(r.metrics.stop_distance_m), int(r.signals['est_diag_resampled'].sum()))")


@pytest.mark.slow
def test_a_seed_gives_the_same_run_on_avx2_and_avx512(tmp_path):
    """The kernels compiled for AVX2 (numba's target, numpy's dispatch and OpenBLAS's
    kernels held below AVX-512) give the host's AVX-512 run to the bit."""
    import os
    import subprocess
    import sys

    from llvmlite import binding
    features = binding.get_host_cpu_features()
    if not features.get("avx512f"):
        pytest.skip("the host has no AVX-512 to compare AVX2 with")
    avx2 = ",".join(("-" + f) if on and f.startswith(("avx512", "amx", "avxvnni")) else
                    (("+" if on else "-") + f) for f, on in features.items())
    held = {"NUMBA_CPU_NAME": "haswell", "NUMBA_CPU_FEATURES": avx2,
            "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512F AVX512CD AVX512_SKX AVX512_CLX "
                                        "AVX512_CNL AVX512_ICL AVX512_SPR",
            "OPENBLAS_CORETYPE": "Haswell"}
    runs = []
    for env in ({}, held):
        cache = tmp_path / f"cache{len(runs)}"
        full = {**os.environ, **env, "NUMBA_CACHE_DIR": str(cache)}
        out = subprocess.run([sys.executable, "-c", _SAME_RUN], env=full, capture_output=True,
                             text=True, check=True)
        runs.append(out.stdout.split())
    assert runs[0] == runs[1]
    assert int(runs[0][1]) > 0                 # (it resampled: the covariance was summed)
