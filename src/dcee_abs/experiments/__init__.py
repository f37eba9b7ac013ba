"""Experiments: studies and reproductions built on :func:`dcee_abs.simulate`."""
