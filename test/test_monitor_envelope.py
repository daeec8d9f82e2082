"""Moving-window peak: hand cases, a brute-force max over the window on random data, resets, cost."""
import time

import numpy as np
import pytest

from rotor_twin.monitor import PeakEnvelope


def test_hand_example_half_open_window():
    # window (t - 0.5, t]; times are exact binary fractions so the boundary is unambiguous
    env = PeakEnvelope(2, 0.5)
    ticks = [(0.0, [1.0, 5.0]), (0.25, [3.0, 2.0]), (0.5, [2.0, 1.0]), (0.75, [0.0, 0.0])]
    expected = [[1.0, 5.0], [3.0, 5.0], [3.0, 2.0], [2.0, 1.0]]   # at 0.5 the tick at 0.0 has left
    for (t, v), want in zip(ticks, expected):
        env.update(t, v)
        np.testing.assert_array_equal(env.value(), want)
    assert env.n_samples == 2


def brute_force(times, peaks, t_now, window_s):
    inside = [p for t, p in zip(times, peaks) if t_now - window_s < t <= t_now]
    return np.max(inside, axis=0) if inside else np.full(peaks[0].shape, np.nan)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_brute_force_on_random_data_with_gaps_and_restarts(seed):
    rng = np.random.default_rng(seed)
    n, window = 8, 1.0
    env = PeakEnvelope(n, window)
    t = 100.0
    times, peaks = [], []
    for k in range(3000):
        r = rng.random()
        if r < 0.003:
            t -= rng.uniform(0.0, 50.0)          # time going backwards: a restart
            times, peaks = [], []
        elif r < 0.01:
            t += rng.uniform(0.5, 3.0)           # a gap, sometimes longer than the window
        else:
            t += rng.choice([0.0, 0.01, rng.uniform(0.0, 0.05)])   # repeats, regular and irregular ticks
        p = rng.exponential(1e4, n)
        if rng.random() < 0.002:
            p[rng.integers(n)] = np.nan          # a NaN peak stays visible while it is in the window
        env.update(t, p)
        times.append(t)
        peaks.append(p)
        if k % 7 == 0 or k > 2900:
            np.testing.assert_array_equal(env.value(), brute_force(times, peaks, t, window))
        if k % 97 == 0:                          # asked later than the last tick
            later = t + rng.uniform(0.0, 2.0)
            np.testing.assert_array_equal(env.value(later), brute_force(times, peaks, later, window))


def test_time_backwards_resets_and_empty_window_is_nan():
    env = PeakEnvelope(3, 1.0)
    assert np.isnan(env.value()).all()                     # nothing yet
    env.update(10.0, [5.0, 6.0, 7.0])
    env.update(10.5, [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(env.value(), [5.0, 6.0, 7.0])
    env.update(2.0, [0.5, 0.25, 0.125])                    # backwards: the old ticks are gone
    np.testing.assert_array_equal(env.value(), [0.5, 0.25, 0.125])
    assert np.isnan(env.value(3.5)).all()                  # asked 1.5 s after the last tick
    env.update(4.0, [2.0, 2.0, 2.0])                       # a gap longer than the window
    np.testing.assert_array_equal(env.value(), [2.0, 2.0, 2.0])


def test_rejects_bad_arguments():
    with pytest.raises(ValueError, match="shape"):
        PeakEnvelope(2, 1.0).update(0.0, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="window_s"):
        PeakEnvelope(2, 0.0)
    with pytest.raises(ValueError, match="n_channels"):
        PeakEnvelope(0, 1.0)


def test_cost_per_update_is_independent_of_window_length(capsys):
    """Printout of the cost (8 channels, 100 Hz); the O(1) claim is checked structurally below."""
    rng = np.random.default_rng(0)
    data = rng.random((6000, 8))
    costs = {}
    for window in (1.0, 30.0):
        env = PeakEnvelope(8, window)
        t0 = time.perf_counter()
        for k in range(len(data)):
            env.update(0.01 * k, data[k])
            env.value()
        costs[window] = (time.perf_counter() - t0) / len(data) * 1e6
    with capsys.disabled():
        print(f"\nPeakEnvelope update + value, 8 channels, 100 Hz: window 1 s {costs[1.0]:.1f} us, "
              f"window 30 s {costs[30.0]:.1f} us per tick")
    # every tick is stored once in the window: the storage is bounded by about two windows of ticks
    env = PeakEnvelope(8, 1.0)
    for k in range(1000):
        env.update(0.01 * k, data[k])
        assert len(env._in_t) + len(env._out_t) <= 2 * 101


@pytest.mark.parametrize("seed", [0, 1])
def test_repeat_is_an_update_with_the_latest_peaks(seed):
    """A twin at rest repeats its peaks: ``repeat(t)`` keeps a run as one tick, with the same values."""
    rng = np.random.default_rng(seed)
    n, window = 4, 0.5
    fast, ref = PeakEnvelope(n, window), PeakEnvelope(n, window)
    assert fast.repeat(0.0) is False                     # nothing to repeat yet
    t, last = 0.0, None
    for _ in range(3000):
        t += rng.choice([0.01, 0.01, 0.05, 0.7]) if rng.random() > 0.002 else -1.0   # gaps, a restart
        if last is None or rng.random() < 0.3:
            last = rng.random(n) * rng.choice([1.0, 10.0])
            fast.update(t, last)
        else:
            before = fast.value()
            moved = fast.repeat(t)
            if not moved:
                np.testing.assert_array_equal(fast.value(), before)
        ref.update(t, last)
        np.testing.assert_array_equal(fast.value(), ref.value())
        later = t + rng.random() * window
        np.testing.assert_array_equal(fast.value(later), ref.value(later))
    assert fast.n_samples <= ref.n_samples
