"""The house's lines that a reader relies on: compiled code in ``_kernels.py`` only,
the Python API above it, the paper's numbers in one module."""

import ast
from pathlib import Path

import numpy as np

import dcee_abs
from dcee_abs.estimation import DoubleCornerModel
from dcee_abs.vehicle import VehicleParams

PACKAGE = Path(dcee_abs.__file__).parent


def _imports(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            yield node.module or ""


def test_numba_is_imported_only_by_kernel_modules():
    offenders = [str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
                 if p.name != "_kernels.py"
                 and any(m.split(".")[0] in ("numba", "llvmlite") for m in _imports(p))
                 # bench reports the CPU (llvmlite); numerics listens to numba's
                 # compile events to show a first run's progress
                 and p.name not in ("bench.py", "numerics.py")]
    assert offenders == []


def test_kernel_modules_hold_no_classes():
    for path in PACKAGE.rglob("_kernels.py"):
        tree = ast.parse(path.read_text())
        assert not [n for n in tree.body if isinstance(n, ast.ClassDef)], path


def test_dcee_asks_the_model_for_predicted_forces():
    """The public method equals predicting with each torque, then the force and peak."""
    model = DoubleCornerModel(VehicleParams())
    rng = np.random.default_rng(3)
    n = 40
    chi = np.column_stack([rng.uniform(5, 20, n), rng.uniform(10, 60, n), rng.uniform(15, 70, n),
                           rng.uniform(4, 21, n), rng.uniform(1.26, 1.6, n),
                           rng.uniform(0.2, 1.6, n), rng.uniform(-12, 1, n)])
    torques = np.array([0.0, 800.0, 2500.0])
    F, F_star = model.predicted_force_and_peak(chi, torques)
    assert F.shape == F_star.shape == (3, n)
    for a, u in enumerate(torques):
        f, fs = model.braking_force_and_peak(model.predict(chi, u))
        assert np.array_equal(F[a], f) and np.array_equal(F_star[a], fs)


def test_dcee_reads_no_private_state_of_the_model():
    source = (PACKAGE / "control" / "dcee.py").read_text()
    assert "model._p" not in source and "._p," not in source
