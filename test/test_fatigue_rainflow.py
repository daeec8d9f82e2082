"""Rainflow counting (ASTM E1049-85 5.4.4), DEL and Miner damage.

Sources: the standard's own rainflow example (ASTM E1049-85, Fig. 6: the load history
-2, 1, -3, 5, -1, 3, -4, 4, -2 gives ranges 3 (1/2), 4 (1 1/2), 6 (1/2), 8 (1), 9 (1/2)); the
``rainflow`` package (an independent implementation of the same standard); and the closed form
DEL = 2A (f T / N_eq)^(1/m) of a sine.  Counts are compared exactly (the same floating-point
ranges), DELs to 1e-12.
"""
import numpy as np
import pytest
import rainflow

from rotor_twin.fatigue import SNCurve, StreamingRainflow, count_cycles, damage_equivalent_load, miner_damage
from rotor_twin.fatigue.rainflow import turning_points

ASTM_SERIES = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]
ASTM_RESULT = {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}


def histogram(c):
    out = {}
    for r, n in zip(c.ranges, c.counts):
        out[float(r)] = out.get(float(r), 0.0) + float(n)
    return {r: n for r, n in out.items() if r > 0.0}


def streamed(x, chunks, m=4.0):
    s = StreamingRainflow(1, m, keep_cycles=True)
    a = 0
    for n in chunks:
        s.feed(x[a:a + n])
        a += n
    s.feed(x[a:])
    return s


def random_chunks(rng, n):
    sizes = []
    while sum(sizes) < n:
        sizes.append(int(rng.choice([1, 2, 3, 7, 50, 1000])))
    return sizes


def assert_same_cycles(a, b):
    np.testing.assert_array_equal(a.ranges, b.ranges)
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(a.counts, b.counts)


def test_astm_example_batch_streaming_and_library():
    x = np.array(ASTM_SERIES)
    assert histogram(count_cycles(x)) == ASTM_RESULT
    assert histogram(streamed(x, [1] * 9).cycles()) == ASTM_RESULT
    lib = {}
    for r, _, n, _, _ in rainflow.extract_cycles(ASTM_SERIES):
        lib[r] = lib.get(r, 0.0) + n
    assert lib == ASTM_RESULT


def test_astm_example_sampled_densely_with_plateaus_counts_the_same():
    """The same history drawn as a sampled signal: straight ramps between the turning points,
    plateaus of 1-5 samples at some of them and at both ends."""
    rng = np.random.default_rng(3)
    pts = []
    for a, b in zip(ASTM_SERIES, ASTM_SERIES[1:]):
        pts.extend([a] * int(rng.integers(1, 6)))
        pts.extend(np.linspace(a, b, 7)[1:-1])
    pts.extend([ASTM_SERIES[-1]] * 4)
    x = np.array(pts)
    assert histogram(count_cycles(x)) == ASTM_RESULT
    assert_same_cycles(streamed(x, random_chunks(rng, x.size)).cycles(), count_cycles(x))


@pytest.mark.parametrize("seed", range(6))
def test_streaming_equals_batch_on_random_series(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 5000))
    x = np.cumsum(rng.normal(size=n)) + rng.normal(size=n)
    s = streamed(x, random_chunks(rng, n))
    assert_same_cycles(s.cycles(), count_cycles(x))
    assert s.finish_sums()[0] == pytest.approx(count_cycles(x).sum_power(4.0), rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_streaming_equals_batch_on_series_with_plateaus(seed):
    rng = np.random.default_rng(100 + seed)
    x = np.round(np.cumsum(rng.normal(size=3000)) / 2.0)     # integer levels: many plateaus
    x = np.concatenate([[x[0]] * 5, x, [x[-1]] * 5])
    assert np.sum(np.diff(x) == 0) > 300
    assert_same_cycles(streamed(x, random_chunks(rng, x.size)).cycles(), count_cycles(x))


@pytest.mark.parametrize("seed", range(4))
def test_batch_count_agrees_with_the_rainflow_package(seed):
    rng = np.random.default_rng(200 + seed)
    x = np.cumsum(rng.normal(size=4000))
    if seed % 2:
        x = np.round(x)
    ours = count_cycles(x)
    lib = [(r, mn, n) for r, mn, n, _, _ in rainflow.extract_cycles(x) if r > 0]
    ours_rows = [(r, mn, n) for r, mn, n in zip(ours.ranges, ours.means, ours.counts) if r > 0]
    assert len(ours_rows) == len(lib)
    np.testing.assert_allclose(np.array(sorted(ours_rows)), np.array(sorted(lib)), rtol=0, atol=1e-12)


def test_many_channels_at_once_equal_one_at_a_time():
    rng = np.random.default_rng(7)
    y = np.cumsum(rng.normal(size=(3000, 5)), axis=0)
    m = np.array([3.0, 4.0, 5.0, 10.0, 10.0 / 3.0])
    s = StreamingRainflow(5, m, keep_cycles=True)
    for a in range(0, 3000, 17):
        s.feed(y[a:a + 17])
    for c in range(5):
        assert_same_cycles(s.cycles(c), count_cycles(y[:, c]))
        assert s.finish_sums()[c] == pytest.approx(count_cycles(y[:, c]).sum_power(m[c]), rel=1e-12)


def test_state_round_trip_continues_the_count():
    rng = np.random.default_rng(11)
    y = np.cumsum(rng.normal(size=(4000, 2)), axis=0)
    a = StreamingRainflow(2, 4.0)
    a.feed(y[:1500])
    b = StreamingRainflow(2, 4.0)
    b.load_state(a.state())
    b.feed(y[1500:])
    ref = [count_cycles(y[:, c]).sum_power(4.0) for c in range(2)]
    np.testing.assert_allclose(b.finish_sums(), ref, rtol=1e-12)
    with pytest.raises(ValueError, match="sums"):
        b.load_state({**a.state(), "sums": [1.0]})


def test_turning_points():
    np.testing.assert_array_equal(turning_points([0, 1, 1, 2, 2, 1, 0, 0, 3]), [0, 2, 0, 3])
    np.testing.assert_array_equal(turning_points([1, 1, 1]), [1])
    np.testing.assert_array_equal(turning_points([0, 1, 2]), [0, 2])


@pytest.mark.parametrize("m", [3.0, 4.0, 10.0])
def test_del_of_a_sine_is_the_closed_form(m):
    """A cosine of amplitude A and frequency f sampled on its peaks over T = whole periods:
    f T cycles of range 2A, so DEL = 2A (f T / N_eq)^(1/m)."""
    amp, f, t_end, f_eq = 3.5e4, 36.0, 20.0, 1.0
    t = np.arange(0.0, t_end + 1e-12, 1.0 / (f * 40))
    x = amp * np.cos(2 * np.pi * f * t)
    s = StreamingRainflow(1, m)
    for a in range(0, t.size, 333):
        s.feed(x[a:a + 333])
    got = damage_equivalent_load(s.finish_sums()[0], m, t_end, f_eq)
    assert got == pytest.approx(2 * amp * (f * t_end / (f_eq * t_end)) ** (1 / m), rel=1e-12)
    assert damage_equivalent_load(s.finish_sums()[0], m, t_end, 0.5) == pytest.approx(
        2 * amp * (f * t_end / (0.5 * t_end)) ** (1 / m), rel=1e-12)


def test_miner_damage_of_constant_amplitude_cycles():
    curve = SNCurve(wohler_m=4.0, s_ref_n=1e6, n_ref_cycles=2e6)
    s = 2e5
    n_fail = curve.cycles_to_failure(s)
    assert n_fail == pytest.approx(2e6 * 5 ** 4)
    assert miner_damage(1000 * s ** 4, curve) == pytest.approx(1000 / n_fail, rel=1e-12)
