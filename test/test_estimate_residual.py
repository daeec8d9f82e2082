"""The NIS residual test: false alarms at the budget, thresholds against simulation, detection delay, baseline.

Sources: the healthy NIS of a consistent filter is chi-square with m dof, independent between steps
(Bar-Shalom et al. 2001, section 5.4), so healthy data are drawn as chi2_m samples; the CUSUM's ARL is
checked against a Monte-Carlo run length, its detection delay against Wald's approximation
h / E_1[s] (Basseville and Nikiforov 1993, eq. (5.2.50)).
"""
import numpy as np
import pytest
from scipy import stats

from rotor_twin.estimate.residual import ResidualSettings, ResidualTest, nis_speed_profile
from rotor_twin.estimate.thresholds import SECONDS_PER_DAY, Detection, chi2_llr, cusum_arl, cusum_height, siegmund_arl
from rotor_twin.monitor import levels

M, RATE = 4, 100.0


def stamps(n, rate=RATE, t0_s=0.0):
    return (np.int64(round(t0_s * 1e9)) + np.arange(n, dtype=np.int64) * int(round(1e9 / rate)))


def test_six_healthy_hours_at_one_alarm_a_day_raise_none_and_the_window_tail_is_chi_square():
    n = int(6 * 3600 * RATE)                     # expected false alarms 6 h x 1/day = 0.25
    rng = np.random.default_rng(0)
    nis = rng.chisquare(M, n)
    test = ResidualTest(ResidualSettings(M, RATE, settle_s=0.0))
    run = test.run(stamps(n), nis)
    assert run.alarms == [] and test.status().level == 0
    sums = run.window_sum[np.isfinite(run.window_sum)]
    W = test.settings.window_steps
    assert len(sums) == n // W
    dof = M * W
    for p in (0.5, 0.9, 0.99, 0.999):             # empirical tail against the chi2(m W) quantiles
        k = np.sum(sums > stats.chi2.ppf(p, dof))
        lo, hi = stats.binom.ppf([1e-4, 1 - 1e-4], len(sums), 1 - p)
        assert lo <= k <= hi, (p, k, lo, hi)


def test_the_cusum_height_gives_its_arl_in_a_monte_carlo_run():
    """At a budget high enough to count alarms, the mean run length is ARL_0 (4000 alarms: 1.6 % std)."""
    rate, per_day = 100.0, 2.0 * SECONDS_PER_DAY * 100.0 / 500.0       # ARL_0 = 500 samples per statistic
    s = ResidualSettings(M, rate, alarms_per_day=per_day, warn_per_day=per_day, window_s=1.0, settle_s=0.0)
    test = ResidualTest(s)
    n = 2_000_000
    run = test.run(stamps(n, rate), np.random.default_rng(7).chisquare(M, n))
    k = [a for a in run.alarms if a.kind == "cusum"]
    arl = n / len(k)
    assert abs(arl / 500.0 - 1.0) < 4 * (1 / np.sqrt(len(k))), (arl, len(k))
    # Siegmund's Gaussian form, with the increments' exact mean and std, misses the skewed chi-square
    # increments by more than a factor 2: why the height comes from the Markov chain
    th = test.thresholds
    mu, sd = th.slope * M - th.offset, th.slope * np.sqrt(2 * M)
    assert siegmund_arl(th.cusum_error, mu, sd) > 2 * arl


def test_the_markov_chain_converges_and_disagrees_with_the_gaussian_form_for_chi_square():
    h = [cusum_height(1e6, M, 1.5, bins) for bins in (150, 300, 600)]
    assert abs(h[2] - h[1]) < 0.5 * abs(h[1] - h[0]) and abs(h[2] - h[1]) < 0.01
    slope, off = chi2_llr(M, 1.5)
    assert cusum_arl(h[2], lambda x: stats.chi2.cdf((x + off) / slope, M), 600) == pytest.approx(1e6, rel=1e-4)


@pytest.mark.parametrize("ratio", [1.5, 2.0])
def test_a_nis_mean_shift_is_detected_within_walds_delay(ratio):
    rng = np.random.default_rng(int(ratio * 10))
    t_change = 300.0
    n = int(400 * RATE)
    nis = rng.chisquare(M, n)
    k0 = int(t_change * RATE)
    nis[k0:] *= ratio
    test = ResidualTest(ResidualSettings(M, RATE, settle_s=60.0))
    run = test.run(stamps(n), nis)
    first = run.alarms[0]
    th = test.thresholds
    drift = th.slope * M * ratio - th.offset          # E_1[s] per sample
    bound_s = 2.0 * th.cusum_error / drift / RATE     # twice Wald's mean delay h / E_1[s]
    delay = first.t_ns * 1e-9 - t_change
    print(f"NIS x{ratio}: {first.kind} alarm after {delay:.2f} s (bound {bound_s:.2f} s), "
          f"onset {first.onset_ns * 1e-9:.2f} s")
    assert 0.0 < delay < bound_s, (delay, bound_s, first)
    assert abs(first.onset_ns * 1e-9 - t_change) < max(delay, test.settings.window_s), first
    assert test.status().level == 2 and "since about" in test.status().message


def test_a_biased_healthy_nis_is_learned_over_the_settling_period():
    rng = np.random.default_rng(3)
    n = int(3600 * RATE)
    nis = 1.3 * rng.chisquare(M, n)               # a reduced model's bias: mean 1.3 m
    test = ResidualTest(ResidualSettings(M, RATE, settle_s=60.0))
    assert test.status().message.endswith("baseline")
    run = test.run(stamps(n), nis)
    assert test.baseline == pytest.approx(1.3 * M, rel=0.02) and run.alarms == []
    blind = ResidualTest(ResidualSettings(M, RATE, settle_s=0.0)).run(stamps(n), nis)
    assert len(blind.alarms) > 10                 # without the baseline, the bias is an alarm


def test_streaming_and_batch_agree_bitwise_and_nan_is_skipped():
    rng = np.random.default_rng(11)
    n = 5000
    nis = rng.chisquare(M, n) * np.where(np.arange(n) > 3000, 2.5, 1.0)
    nis[100:110] = np.nan
    s = ResidualSettings(M, RATE, settle_s=5.0, window_s=2.0)
    batch = ResidualTest(s)
    b = batch.run(stamps(n), nis)
    stream = ResidualTest(s)
    g = []
    for t, x in zip(stamps(n).tolist(), nis.tolist()):
        st = stream.update(t, x)
        g.append(stream.g)
    assert np.array_equal(np.array(g), b.cusum) and stream.alarms == batch.alarms
    assert st == batch.status() and st.level == 2


@pytest.mark.parametrize("kw, key", [({"n_sensors": 0}, "n_sensors"), ({"rate_hz": -1.0}, "rate_hz"),
                                     ({"alarms_per_day": 0.0}, "alarms_per_day"), ({"shift": 1.0}, "shift"),
                                     ({"warn_per_day": 0.5}, "warn_per_day"), ({"settle_s": float("nan")}, "settle_s"),
                                     ({"baseline_nis_mean": 0.0}, "baseline_nis_mean")])
def test_bad_settings_name_their_key(kw, key):
    args = {"n_sensors": M, "rate_hz": RATE} | kw
    with pytest.raises(ValueError, match=f"^{key}: "):
        ResidualSettings(**args)


def test_detection_is_shaped_as_the_monitors_status():
    """The node copies either into a DiagnosticStatus: same fields, same level values."""
    from dataclasses import fields

    from rotor_twin.estimate import thresholds
    assert [f.name for f in fields(Detection)] == [f.name for f in fields(levels.Status)]
    assert (thresholds.OK, thresholds.WARN, thresholds.ERROR, thresholds.STALE) == \
        (levels.OK, levels.WARN, levels.ERROR, levels.STALE)


def test_warn_between_the_warn_and_error_heights():
    test = ResidualTest(ResidualSettings(M, RATE, settle_s=0.0))
    th = test.thresholds
    v = (1.0 + th.offset) / th.slope                  # each sample adds 1 to the CUSUM
    k = int(np.ceil(th.cusum_warn))
    assert k < th.cusum_error
    for i in range(k):
        st = test.update(i * 10_000_000, v)
    assert st.level == 1 and "near the limit" in st.message and test.g == pytest.approx(k)
    st = test.update(k * 10_000_000, 0.0)             # a small NIS pulls it back
    assert test.g < th.cusum_warn and st.level == 0


def test_partial_rows_judge_each_window_by_its_dof_and_keep_the_budget():
    """NIS of d_k of m samples (chi2 with d_k dof, d_k in 1..m, runs of 50 steps): a window's alarm
    probability is its design one (0.2 here: half the budget), and the CUSUM's run length no shorter than with m."""
    rate, per_day = 100.0, 2.0 * SECONDS_PER_DAY * 100.0 / 500.0       # ARL_0 = 500, per-window alpha 0.2
    s = ResidualSettings(M, rate, alarms_per_day=per_day, warn_per_day=per_day, window_s=1.0, settle_s=0.0)
    n = 400_000
    rng = np.random.default_rng(21)
    dof = np.repeat(rng.integers(1, M + 1, n // 50), 50)
    nis = rng.chisquare(dof)
    test = ResidualTest(s)
    run = test.run(stamps(n, rate), nis, dof=dof)
    windows = [a for a in run.alarms if a.kind == "window"]
    nw = n // s.window_steps
    assert abs(len(windows) / nw - 0.2) < 4 * np.sqrt(0.16 / nw), len(windows) / nw
    k = len([a for a in run.alarms if a.kind == "cusum"])
    assert n / k > 500.0 * (1 - 4 / np.sqrt(k)), (n / k, k)
    # with the m-dof limits, these windows would almost never alarm: the dof matter
    assert np.mean(run.window_sum[np.isfinite(run.window_sum)] >= test.thresholds.window_error) < 0.05


def test_a_window_against_a_learned_baseline_keeps_its_probability_by_the_f_law():
    """600 healthy runs, each learning its baseline from 6 s and judging ten 1 s windows: the share of windows
    over the limit is the design 0.05 (per-run counts are independent; the windows of a run share the baseline).
    The chi-square limit, blind to the baseline's own error, would be passed by about 0.064 of them."""
    rate, per_day = 100.0, 2.0 * 0.05 * SECONDS_PER_DAY              # per-window alpha 0.05 at W = 100
    s = ResidualSettings(M, rate, alarms_per_day=per_day, warn_per_day=per_day, window_s=1.0, settle_s=6.0)
    rng = np.random.default_rng(23)
    runs, n = 600, 1600
    counts, chi2_counts = [], []
    test = ResidualTest(s)                                          # its heights solved once
    for _ in range(runs):
        test.reset()
        r = test.run(stamps(n, rate), rng.chisquare(M, n))
        ws = r.window_sum[np.isfinite(r.window_sum)]
        assert len(ws) == 10 and test.baseline_dof == 600 * M
        counts.append(sum(a.kind == "window" for a in r.alarms))
        chi2_counts.append(int(np.sum(ws >= test.thresholds.window_error)))
    assert test.window_limit == pytest.approx(M * 100 * stats.f.isf(0.05, M * 100, 600 * M), rel=1e-12)
    frac, se = np.mean(counts) / 10, np.std(counts) / 10 / np.sqrt(runs)
    assert abs(frac - 0.05) < 4 * se, (frac, se)
    assert np.mean(chi2_counts) / 10 > 0.05 + 3 * se


def test_dof_of_full_rows_is_the_test_without_dof_and_zero_dof_is_skipped():
    n = 5000
    rng = np.random.default_rng(3)
    nis = 1.3 * rng.chisquare(M, n)
    a, b = (ResidualTest(ResidualSettings(M, RATE, settle_s=5.0)) for _ in range(2))
    ra, rb = a.run(stamps(n), nis), b.run(stamps(n), nis, dof=np.full(n, M))
    for x, y in zip(ra[:3], rb[:3]):
        np.testing.assert_array_equal(x, y)
    assert a.baseline == b.baseline and a.status() == b.status()
    c = ResidualTest(ResidualSettings(M, RATE, settle_s=5.0))
    dof = np.full(n, M)
    dof[::7] = 0
    rc = c.run(stamps(n), nis, dof=dof)
    assert np.all(np.isnan(rc.q[::7]))
    with pytest.raises(ValueError, match="dof"):
        c.run(stamps(3), np.ones(3), dof=[1, 2, M + 1])


def test_a_speed_dependent_baseline_is_judged_against_its_shape():
    """Healthy NIS of mean mu(Omega) = 3.9 shape(Omega), the speed wandering over the table (turbulence-like):
    with the shape the level is learned and an hour is quiet; without it the speed itself raises alarms."""
    rng = np.random.default_rng(7)
    n = int(3600 * RATE)
    t = np.arange(n) / RATE
    speeds, shape = (0.6, 0.8, 1.0), (1.0, 0.98, 0.90)
    omega = 0.8 + 0.2 * np.sin(2 * np.pi * t / 300.0)
    nis = 3.9 / 4.0 * np.interp(omega, speeds, shape) * rng.chisquare(M, n)
    s = ResidualSettings(M, RATE, settle_s=60.0, window_s=10.0, baseline_shape_speeds_rad_s=speeds,
                         baseline_shape=shape)                     # 10 s windows: the ones a drift shows in
    test = ResidualTest(s)
    run = test.run(stamps(n), nis, omega)
    c = 3.9 * np.mean(np.interp(omega[:int(60 * RATE)], speeds, shape)) / np.mean(np.interp(omega[:int(60 * RATE)],
                                                                                            speeds, shape))
    assert test.baseline == pytest.approx(c, rel=0.01) and run.alarms == []
    flat = ResidualTest(ResidualSettings(M, RATE, settle_s=60.0, window_s=10.0)).run(stamps(n), nis)
    assert len(flat.alarms) > 5
    with pytest.raises(ValueError, match="^omega_rad_s: "):
        ResidualTest(s).run(stamps(10), nis[:10])


def test_the_speed_profile_of_a_record_is_its_binned_mean():
    w = np.array([1.0, 1.04, 0.96, 2.0, 2.02, 3.0])
    x = np.array([1.0, 2.0, 3.0, 4.0, 6.0, 9.0])
    speeds, mean, counts = nis_speed_profile(w, x, 0.5, min_samples=2)
    assert np.allclose(speeds, [1.0, 2.0]) and np.allclose(mean, [2.0, 5.0]) and list(counts) == [3, 2]


@pytest.mark.parametrize("kw, key", [({"baseline_shape": (1.0, 2.0), "baseline_shape_speeds_rad_s": (1.0,)},
                                      "baseline_shape"),
                                     ({"baseline_shape": (1.0, 0.0), "baseline_shape_speeds_rad_s": (1.0, 2.0)},
                                      "baseline_shape"),
                                     ({"baseline_shape": (1.0, 1.0), "baseline_shape_speeds_rad_s": (2.0, 1.0)},
                                      "baseline_shape_speeds_rad_s")])
def test_bad_shapes_name_their_key(kw, key):
    with pytest.raises(ValueError, match=f"^{key}: "):
        ResidualSettings(M, RATE, **kw)
