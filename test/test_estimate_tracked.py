"""The tracked-change (amplitude) test: threshold against Monte Carlo, no false alarm in 6 h, a x1.2 step.

Sources: Siegmund's ARL approximation of the Gaussian CUSUM (Siegmund 1985, eq. (2.56)), checked by
a Monte-Carlo run length; the identified amplitude is produced by an independent scalar steady-state
Kalman filter of a random walk (closed-form Riccati solution), whose error is AR(1) with the time
constant sigma^2 / w^2 the test's spacing is chosen from.
"""
import math

import numpy as np
import pytest
from scipy import signal, stats

from rotor_twin.estimate.thresholds import SECONDS_PER_DAY
from rotor_twin.estimate.tracked import TrackedSettings, TrackedTest, amplitude_correlation_s

RATE, WALK, MEAS_STD = 100.0, 0.002, 0.125


def stamps(n, rate=RATE):
    return np.arange(n, dtype=np.int64) * int(round(1e9 / rate))


def scalar_filter(truth, rng):
    """Steady-state Kalman filter of y = alpha + v (std MEAS_STD) with alpha a random walk of rate WALK."""
    q, r = WALK ** 2 / RATE, MEAS_STD ** 2
    p_prior = 0.5 * (q + math.sqrt(q * q + 4 * q * r))
    gain = p_prior / (p_prior + r)
    std = math.sqrt((1 - gain) * p_prior)
    y = truth + MEAS_STD * rng.standard_normal(len(truth))
    est = signal.lfilter([gain], [1.0, -(1.0 - gain)], y, zi=[(1 - gain) * truth[0]])[0]
    return est, np.full(len(truth), std)


def test_siegmund_height_gives_its_arl_in_a_monte_carlo_run():
    arl = 200.0                                       # judgements; per_day from it at 1 judgement per second
    s = TrackedSettings(alarms_per_day=SECONDS_PER_DAY / arl, warn_per_day=SECONDS_PER_DAY / arl,
                        decorrelation_s=1.0, baseline=1.0)
    test = TrackedTest(s)
    n = 400_000
    z = np.random.default_rng(5).standard_normal(n)
    _, _, alarms = test.run(np.arange(n, dtype=np.int64) * 1_000_000_000, 1.0 + 0.01 * z, np.full(n, 0.01))
    assert abs(n / len(alarms) / arl - 1.0) < 4 / math.sqrt(len(alarms)), (n / len(alarms), len(alarms))


def test_six_healthy_hours_of_an_identified_amplitude_raise_no_alarm():
    rng = np.random.default_rng(0)
    n = int(6 * 3600 * RATE)
    est, std = scalar_filter(np.ones(n), rng)
    tau = amplitude_correlation_s(std[0], WALK)
    s = TrackedSettings(decorrelation_s=3 * tau, settle_s=600.0, direction="both")
    test = TrackedTest(s)
    z, g, alarms = test.run(stamps(n), est, std)
    assert alarms == [] and test.status().level == 0
    zj = z[np.isfinite(z)]
    assert len(zj) == pytest.approx((6 * 3600 - 600) / (3 * tau), abs=2)
    # a constant truth: the filter's std (which includes the walk) over-states the error by about sqrt(2)
    assert np.std(zj) < 0.85 and abs(np.mean(zj)) < 0.25
    assert stats.kstest(zj / np.std(zj), "norm").pvalue > 1e-3


def test_a_step_of_twenty_percent_is_detected_and_dated():
    rng = np.random.default_rng(1)
    t0, n = 300.0, int(400 * RATE)
    truth = np.where(np.arange(n) / RATE >= t0, 1.2, 1.0)
    est, std = scalar_filter(truth, rng)
    tau = amplitude_correlation_s(std[0], WALK)
    spacing = 3 * tau
    test = TrackedTest(TrackedSettings(decorrelation_s=spacing, settle_s=200.0), name="pole_passing")
    _, _, alarms = test.run(stamps(n), est, std)
    a = alarms[0]
    # filter lag: alpha_hat reaches alpha_0 + x sigma after -tau ln(1 - x sigma / 0.2); the CUSUM needs
    # at most two judgements after that (h / (d (x - d/2)) < 2 with x = h / d + d)
    x = test.height / 3.0 + 3.0
    lag = -tau * math.log(1 - x * math.hypot(std[0], test.baseline_std) / 0.2)
    delay = a.t_ns * 1e-9 - t0
    print(f"x1.2 step: tau {tau:.2f} s, h {test.height:.3f}, delay {delay:.2f} s (bound {lag + 2 * spacing:.2f} s), "
          f"onset {a.onset_ns * 1e-9:.2f} s")
    assert 0 < delay <= lag + 2 * spacing, (delay, lag, spacing)
    assert t0 - spacing <= a.onset_ns * 1e-9 <= t0 + lag, a
    st = test.status()
    assert st.level == 2 and "pole_passing: amplitude growth" in st.message and st.values["onset_s"]


def test_streaming_equals_batch():
    rng = np.random.default_rng(2)
    n = 30000
    truth = np.where(np.arange(n) > 20000, 1.3, 1.0)
    est, std = scalar_filter(truth, rng)
    s = TrackedSettings(decorrelation_s=2.0, settle_s=60.0, direction="both")
    b = TrackedTest(s)
    b.run(stamps(n), est, std)
    st = TrackedTest(s)
    for t, a, sd in zip(stamps(n).tolist(), est.tolist(), std.tolist()):
        last = st.update(t, a, sd)
    assert st.alarms == b.alarms and last == b.status() and b.alarms


@pytest.mark.parametrize("kw, key", [({"decorrelation_s": 0.0}, "decorrelation_s"),
                                     ({"shift_sigma": -1}, "shift_sigma"),
                                     ({"settle_s": 0.0}, "settle_s"), ({"baseline": -1.0}, "baseline"),
                                     ({"direction": "down"}, "direction"), ({"warn_per_day": 0.1}, "warn_per_day"),
                                     ({"alarms_per_day": "x"}, "alarms_per_day")])
def test_bad_settings_name_their_key(kw, key):
    with pytest.raises(ValueError, match=f"^{key}: "):
        TrackedSettings(**kw)


def test_a_learned_scale_keeps_the_budget_when_the_filter_is_over_confident():
    """The amplitude wanders 1.3 times the reported std (the 10 MW shaft's cm 40 twin in turbulence): the
    learned scale is about 1.3 and 6 h at 1 alarm a day stay quiet; without it the alarms come far too often."""
    rng = np.random.default_rng(9)
    n = int(6 * 3600 * 10)
    t = stamps(n, 10.0)
    a = 1.0 + 1.3 * 0.002 * rng.standard_normal(n)
    s = TrackedSettings(decorrelation_s=1.0, settle_s=600.0, learn_scale=True)
    test = TrackedTest(s)
    _, _, alarms = test.run(t, a, np.full(n, 0.002))
    assert test.scale == pytest.approx(1.3, rel=0.03) and alarms == []
    _, _, blind = TrackedTest(TrackedSettings(decorrelation_s=1.0, settle_s=600.0)).run(t, a, np.full(n, 0.002))
    assert len(blind) > 5


def test_relearning_after_an_alarm_judges_from_the_new_level():
    n = 4000
    t = stamps(n, 10.0)
    a = np.where(np.arange(n) >= 2000, 1.2, 1.0) + 0.002 * np.random.default_rng(2).standard_normal(n)
    s = TrackedSettings(decorrelation_s=1.0, settle_s=60.0, relearn_after_alarm=True)
    test = TrackedTest(s)
    _, _, alarms = test.run(t, a, np.full(n, 0.002))
    assert len(alarms) == 1 and test.baseline == pytest.approx(1.2, abs=0.002) and test.level == 2
    _, _, again = TrackedTest(TrackedSettings(decorrelation_s=1.0, settle_s=60.0)).run(t, a, np.full(n, 0.002))
    assert len(again) > 10
    with pytest.raises(ValueError, match="^relearn_after_alarm: "):
        TrackedSettings(baseline=1.0, relearn_after_alarm=True)
