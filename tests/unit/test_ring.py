"""A toothed ring's reading predicted from each particle's own past
(``estimation/ring.py``, ``RingReadingVariance.window``; DCEE's ``ring_windows``)."""

import numpy as np
import pytest

from dcee_abs.control.signals import RingReadingVariance
from dcee_abs.estimation import _kernels as kernels
from dcee_abs.estimation.ring import RingHistory, RingWindow

from test_sensors import _ring_run

DT, PITCH = 1e-3, 2 * np.pi / 48


def _history(speeds):
    """One particle whose front wheel had ``speeds`` at the last period ends (oldest first)."""
    h = RingHistory(DT, periods=len(speeds))
    values = np.zeros((1, 7))
    values[0, 1] = values[0, 2] = speeds[0]
    h.reset(values)
    for w in speeds[1:]:
        values[0, 1] = values[0, 2] = w
        h.push(values)
    return h, values


def test_an_interval_mean_of_a_linear_speed_is_the_speed_at_the_middle():
    """Speeds falling 2 rad/s a period: the mean over any window (fractional ends too)
    is the speed half-way along it; a window past the history is cut there; a
    window of no length is the speed at its end."""
    back = np.arange(20.0)                       # periods ago
    h, values = _history(list(50.0 + 2.0 * back[::-1]))   # now 50, 2 rad/s more a period back
    for end, length in ((0.0, 3.0), (0.5, 2.6), (3.25, 7.7), (1.0, 0.0)):
        out = np.empty(1)
        kernels.interval_means(h._h, h._head, 0, end, length, out)
        assert out[0] == pytest.approx(50.0 + 2.0 * (end + 0.5 * length), rel=1e-12)
    out = np.empty(1)
    kernels.interval_means(h._h, h._head, 0, 15.0, 30.0, out)     # cut at 19 periods back
    assert out[0] == pytest.approx(50.0 + 2.0 * 17.0, rel=1e-12)


def test_a_history_is_resampled_and_moved_with_its_particles():
    h = RingHistory(DT, periods=4)
    values = np.zeros((2, 7))
    values[:, 1] = [10.0, 20.0]
    values[:, 2] = [11.0, 21.0]
    h.reset(values)
    values[:, 1] += 1.0
    h.push(values)
    h.take(np.array([1, 1]))
    assert np.all(h._h[:, :, 0] >= 20.0) and np.all(h._h[:, :, 1] >= 21.0)
    h.shift(np.array([[0.5, 0.0], [0.0, -1.0]]))
    w = [None, RingWindow(0.0, 0.0), RingWindow(0.0, 0.0)]
    obs = h.observed(values, np.array([0.0, 21.0, 21.0]), w)
    assert obs[:, 1].tolist() == [21.5, 21.0] and obs[:, 2].tolist() == [21.0, 20.0]
    with pytest.raises(ValueError, match="periods"):
        RingHistory(DT, periods=1)


def _windows_of(speeds):
    """Per period: the ring's reading, its window and the true wheel's mean over it."""
    w, reading = _ring_run(speeds)
    ring = RingReadingVariance(48, DT, 0.5)
    h = RingHistory(DT, periods=64)
    values = np.zeros((1, 7))
    out = []
    for k, (wk, x) in enumerate(zip(w, reading)):
        values[0, 1] = values[0, 2] = wk
        h.reset(values) if k == 0 else h.push(values)
        ring.variance(k * DT, x)
        win = ring.window(k * DT, x)
        seen = h.observed(values, np.array([0.0, x, x]), [None, win, None])[0, 1]
        out.append((x, win, seen, wk))
    return out


def test_the_true_wheel_s_mean_over_a_reading_s_window_is_the_reading():
    """A wheel braked steadily at 300 rad/s^2 from 60 rad/s: each reading is one tooth
    over the time between two edges, which the ring interpolates within their periods;
    the window ends half a period before the reading came, so the true wheel's mean
    over it is the reading to within the acceleration times half a period (where in its
    period the edge fell), against a reading that is up to 1.5 intervals behind the
    wheel now.  A lower reading whose interval is at least the time since the last one
    came may be a first overdue bound, which its readings cannot tell from an edge: it
    is taken for a bound in the period it comes, and for a mean once held into a second
    (a bound changes every period)."""
    out = _windows_of(60.0 - 300.0 * np.arange(120) * DT)
    errs = np.array([abs(seen - x) for x, win, seen, _ in out[5:]
                     if win is not None and not win.bound])
    behind = [abs(x - wk) for x, win, _, wk in out[5:]]
    assert len(errs) > 80
    assert max(errs) <= 300.0 * 0.5 * DT + 1e-9
    assert np.median(errs) < 0.1 * np.median(behind)


def test_an_overdue_reading_is_a_bound_the_true_wheel_keeps_to():
    """A wheel braked from 40 rad/s to a stand at -400 rad/s^2: once the next edge is
    overdue the reading is one tooth over the time since the last edge, a bound; its
    window says so from the second such period on, and the true wheel, slower than the
    bound, is then predicted to read just the bound (no penalty), while a particle
    that had not slowed would read more."""
    t = np.arange(200) * DT
    out = _windows_of(np.maximum(40.0 - 400.0 * t, 0.0))
    bounds = [(x, seen, wk) for x, win, seen, wk in out if win is not None and win.bound]
    assert len(bounds) >= 10
    for x, seen, wk in bounds:
        assert wk < x and seen == x
    lone = RingHistory(DT, periods=64)
    values = np.zeros((1, 7))
    values[0, 1:3] = 30.0
    lone.reset(values)
    x = bounds[-1][0]
    assert lone.observed(values, np.array([0.0, x, x]),
                         [None, RingWindow(0.0005, PITCH / x, True), None])[0, 1] == 30.0


def test_a_lower_reading_is_a_bound_only_in_the_period_it_comes_unless_it_moves_on():
    ring = RingReadingVariance(48, DT, 0.5)
    ring.variance(0.000, 40.0)
    ring.variance(0.003, 38.0)             # lower, and one tooth over more than 3 ms
    assert ring.window(0.003, 38.0).bound
    ring.variance(0.004, 38.0)             # held: it was an edge's mean
    held = ring.window(0.004, 38.0)
    assert not held.bound and held.end_age == pytest.approx(1.5 * DT)
    ring.variance(0.005, 60.0)             # higher: an edge's
    assert not ring.window(0.005, 60.0).bound
    grown = PITCH / (PITCH / 60.0 + DT)     # one more period without an edge: the bound grows
    ring.variance(0.006, grown)
    assert ring.window(0.006, grown).bound and ring.window(0.006, grown).end_age == 0.0
    assert ring.window(0.007, 0.0) is None and ring.window(0.008, np.nan) is None
