"""Speed trend and exceedance forecast, on a synthetic amplitude table with a resonance peak.

Table (one channel 'bearing_2.fy'): speeds 0, 0.5, 0.6, 0.7, 1.0 rad/s, amplitudes 0, 10, 40, 10,
20 kN, warn 30 kN.  The amplitude reaches 30 kN on the way up the peak at
0.5 + (30 - 10) / (40 - 10) * 0.1 = 0.566667 rad/s and leaves it at 0.7 - 20 / 30 * 0.1 =
0.633333 rad/s.  Speeds are fed as exact lines, so the trend is exact to rounding.
"""
import math
import time

import numpy as np
import pytest

from rotor_twin.monitor import (
    OK,
    WARN,
    ExceedanceAlarm,
    ExceedanceForecast,
    ExceedanceSettings,
    PeakEnvelope,
    SpeedTrend,
)
from rotor_twin.monitor.predictive import first_reach, reach_intervals

KN = 1e3
SPEEDS = [0.0, 0.5, 0.6, 0.7, 1.0]
PEAK = [0.0, 10 * KN, 40 * KN, 10 * KN, 20 * KN]


def forecast(amp_columns, warn, horizon_s=15.0, min_rate=1e-3, names=None):
    return ExceedanceForecast(SPEEDS, np.array(amp_columns, float).T, warn, horizon_s, min_rate, trend_window_s=2.0,
                              channel_names=names)


def feed_line(fc, w_end, rate, t_end=2.0, dt=0.01):
    """Speeds on the line omega(t) = w_end + rate (t - t_end) for t in [0, t_end]; the last result."""
    r = None
    for k in range(int(round(t_end / dt)) + 1):
        t = k * dt
        r = fc.update(t, w_end + rate * (t - t_end))
    return r


def test_trend_slope_of_a_noisy_line():
    rng = np.random.default_rng(3)
    tr = SpeedTrend(2.0)
    t = 1e5 + np.arange(6000) * 0.01          # 60 s at 100 Hz, far from t = 0, many window turnovers
    w = 1.0 + 0.02 * (t - t[0]) + rng.normal(0.0, 0.005, t.size)
    for k in range(t.size):
        tr.update(t[k], w[k])
        if k in (150, 3001, 5999):
            tk, wk = t[:k + 1], w[:k + 1]
            inside = tk > t[k] - 2.0
            ref = np.polyfit(tk[inside] - t[k], wk[inside], 1)[0]     # independent least squares
            assert tr.rate() == pytest.approx(ref, rel=0, abs=1e-9)
    # standard error of the slope: 0.005 / sqrt(200 * 2^2 / 12) = 6.1e-4 rad/s^2; 5 of them
    assert tr.rate() == pytest.approx(0.02, abs=3e-3)
    assert tr.n_samples == 200


def test_trend_readiness_nan_and_restart():
    tr = SpeedTrend(2.0, min_samples=5, min_span_fraction=0.5)
    for k in range(100):                      # 0.99 s of samples: less than half the window
        tr.update(0.01 * k, 1.0)
    assert not tr.ready
    tr.update(1.0, 1.0)
    assert tr.ready and tr.rate() == 0.0
    tr.update(1.01, math.nan)
    assert tr.ignored == 1 and tr.n_samples == 101
    tr.update(0.0, 1.0)                       # time going backwards starts again
    assert tr.n_samples == 1 and math.isnan(tr.rate()) and not tr.ready


def test_reach_intervals_and_first_reach_by_hand():
    iv = reach_intervals(np.array(SPEEDS), np.array(PEAK), 30 * KN)
    assert len(iv) == 1 and iv[0] == pytest.approx((0.5 + 2 / 30, 0.7 - 2 / 30))
    # table edges above the limit extend to infinity (the table is held constant outside)
    (a0, b0), (a1, b1) = reach_intervals(np.array([0.0, 1.0, 2.0]), np.array([35.0, 10.0, 35.0]), 30.0)
    assert (a0, b1) == (-math.inf, math.inf) and (b0, a1) == pytest.approx((0.2, 1.8))
    assert first_reach(iv, 0.4, 0.9) == pytest.approx(0.566667, abs=1e-6)
    assert first_reach(iv, 0.9, 0.4) == pytest.approx(0.633333, abs=1e-6)
    assert first_reach(iv, 0.6, 0.0) == 0.6                 # already inside
    assert first_reach(iv, 0.4, 0.55) is None               # stops short of the peak


def test_fires_on_a_resonance_between_now_and_the_extrapolated_speed():
    # 0.40 rad/s rising at 0.02 rad/s^2; in 15 s it would be at 0.70 rad/s, where the amplitude
    # (10 kN) is far below warn: only the peak in between can fire.  Reached at 0.566667 rad/s,
    # tau = (0.566667 - 0.4) / 0.02 = 8.3333 s.
    flat = [5 * KN] * 5
    fc = forecast([PEAK, flat], [30 * KN, 30 * KN], names=["bearing_2.fy", "bearing_3.fx"])
    r = feed_line(fc, 0.40, 0.02)
    assert r.level == WARN
    assert r.channel == "bearing_2.fy"
    assert r.time_to_exceed_s == pytest.approx(25 / 3, abs=1e-6)
    assert r.speed_at_exceedance_rad_s == pytest.approx(0.4 + 0.5 / 3, abs=1e-9)
    np.testing.assert_allclose(r.channel_time_to_exceed_s, [25 / 3, math.inf], atol=1e-6)
    # 0.02 rad/s^2 = 0.191 rpm/s; 0.566667 rad/s = 5.411 rpm
    assert r.message == "bearing_2.fy forecast to exceed 30.0 kN in 8.3 s (speed rising 0.19 rpm/s, reaches 5.4 rpm)"
    assert r.values["time_to_exceed_s"] == "8.33333" and r.values["channel"] == "bearing_2.fy"
    # the same situation with a 5 s horizon does not reach the peak
    fc = forecast([PEAK], 30 * KN, horizon_s=5.0)
    assert feed_line(fc, 0.40, 0.02).level == OK


def test_falling_or_flat_speed_gives_no_forecast():
    fc = forecast([PEAK], 30 * KN)
    r = feed_line(fc, 0.40, -0.02)           # falling away from the peak, down to 0.1 rad/s
    assert r.level == OK and math.isinf(r.time_to_exceed_s) and r.channel is None
    assert r.message.startswith("no exceedance forecast within 15.0 s")
    fc = forecast([PEAK], 30 * KN)
    r = feed_line(fc, 0.40, 0.0)
    assert r.level == OK and r.message.startswith("no forecast: speed steady at 3.8 rpm")
    # a slow rise that would reach the peak in 100 s is below min_rate: steady
    fc = forecast([PEAK], 30 * KN, horizon_s=100.0, min_rate=1e-3)
    assert feed_line(fc, 0.55, 0.0005).level == OK
    fc = forecast([PEAK], 30 * KN, horizon_s=100.0, min_rate=1e-4)
    r = feed_line(fc, 0.55, 0.0005)          # (0.566667 - 0.55) / 0.0005 = 33.333 s
    assert r.level == WARN and r.time_to_exceed_s == pytest.approx(100 / 3, abs=1e-4)


def test_falling_through_a_resonance_below_fires():
    # 0.80 rad/s falling at 0.02 rad/s^2 meets the peak's upper edge 0.633333 rad/s after 8.3333 s
    fc = forecast([PEAK], 30 * KN)
    r = feed_line(fc, 0.80, -0.02)
    assert r.level == WARN and r.time_to_exceed_s == pytest.approx(25 / 3, abs=1e-6)
    assert "speed falling 0.19 rpm/s, reaches 6.0 rpm" in r.message          # 0.633333 rad/s = 6.048 rpm


def test_already_above_is_tau_zero_and_left_to_the_alarm():
    fc = forecast([PEAK], 30 * KN)
    r = feed_line(fc, 0.60, 0.0)
    assert r.level == OK and r.channel_time_to_exceed_s[0] == 0.0 and math.isinf(r.time_to_exceed_s)
    assert "already at or above warn: ch0" in r.message and r.values["already_above"] == "ch0"
    assert not fc.trend.ready or fc.trend.rate() == pytest.approx(0.0, abs=1e-12)


def test_extrapolation_is_clamped_to_the_table():
    # second channel rises 10 -> 35 kN over 0.7 -> 1.0 rad/s: reaches 30 kN at 0.94 rad/s
    edge = [0.0, 0.0, 0.0, 10 * KN, 35 * KN]
    fc = forecast([PEAK, edge], 30 * KN)
    r = feed_line(fc, 0.90, 0.02)            # 0.9 + 0.3 = 1.2 rad/s clamps to 1.0
    assert r.level == WARN and r.channel == "ch1" and r.time_to_exceed_s == pytest.approx(2.0, abs=1e-6)
    fc = forecast([PEAK, edge], 30 * KN)
    r = feed_line(fc, 1.5, 0.02)             # beyond the table: read at 1.0 rad/s, already above
    assert r.speed_rad_s == 1.0 and r.level == OK and r.channel_time_to_exceed_s[1] == 0.0


def test_not_ready_and_bad_tables():
    fc = forecast([PEAK], 30 * KN)
    r = fc.update(0.0, 0.4)
    assert r.level == OK and r.message.startswith("no forecast: speed trend not ready")
    r = fc.update(0.01, math.nan)
    assert r.level == OK and r.message == "no forecast: speed not a number (nan)" and r.values.keys() == \
        fc.update(0.02, 0.4).values.keys()
    with pytest.raises(ValueError, match="strictly increasing"):
        ExceedanceForecast([0.0, 1.0, 1.0], np.ones((3, 1)), 1.0, 10.0, 0.0)
    with pytest.raises(ValueError, match="shapes"):
        ExceedanceForecast([0.0, 1.0], np.ones((3, 1)), 1.0, 10.0, 0.0)
    with pytest.raises(ValueError, match="warn_n"):
        ExceedanceForecast([0.0, 1.0], np.ones((2, 2)), [1.0, 2.0, 3.0], 10.0, 0.0)


def test_benchmark_per_tick_cost(capsys):
    """Printout, not an assertion: envelope + exceedance + forecast for 8 channels at 100 Hz."""
    rng = np.random.default_rng(0)
    n, n_ticks = 8, 6000
    speeds = np.linspace(0.0, 2.7, 100)
    amp = 20 * KN * (speeds[:, None] / 0.9) ** 2 / (1 + 50 * (speeds[:, None] - 1.2) ** 2) + rng.random((100, n)) * KN
    names = [f"bearing_{b}.{a}" for b in range(1, 5) for a in ("fx", "fy")]
    env = PeakEnvelope(n, 1.0)
    alarm = ExceedanceAlarm(ExceedanceSettings(30 * KN, 40 * KN, 0.1, 0.5, 2.0), names)
    fc = ExceedanceForecast(speeds, amp, 30 * KN, 10.0, 1e-3, 2.0, names)
    peaks = rng.random((n_ticks, n)) * 35 * KN
    omega = 0.5 + 0.002 * np.arange(n_ticks) * 0.01
    cost = {}
    for part in ("envelope", "exceedance", "forecast"):
        t0 = time.perf_counter()
        for k in range(n_ticks):
            t = 0.01 * k
            if part == "envelope":
                env.update(t, peaks[k])
                env.value()
            elif part == "exceedance":
                alarm.update(t, peaks[k])
            else:
                fc.update(t, omega[k])
        cost[part] = (time.perf_counter() - t0) / n_ticks * 1e6
    t0 = time.perf_counter()
    for _ in range(600):
        alarm.summary()
        [a.message for a in alarm.alarms]
    cost["summary"] = (time.perf_counter() - t0) / 600 * 1e6
    with capsys.disabled():
        print(f"\nper tick, 8 channels: envelope {cost['envelope']:.1f} us, exceedance {cost['exceedance']:.1f} us, "
              f"forecast {cost['forecast']:.1f} us, total "
              f"{cost['envelope'] + cost['exceedance'] + cost['forecast']:.1f} us; "
              f"bearing summaries + channel messages {cost['summary']:.1f} us per call")
