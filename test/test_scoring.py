"""Forecast scores (rotor_twin.monitor.scoring) on hand-made runs whose answers are known."""
import numpy as np

from rotor_twin.monitor.scoring import combine, reliability, score_run


def _truth(onsets, t_end=200.0, dt=0.01, length=2.0):
    t = np.arange(0.0, t_end + dt / 2, dt)
    on = np.zeros((t.size, 1), dtype=bool)
    for a in onsets:
        on[(t >= a) & (t < a + length), 0] = True
    return t, on


def test_a_warning_held_from_15_s_before_the_onset_is_forecast_and_true():
    t, on = _truth([100.0])
    ft = np.arange(0.0, 201.0)
    p = ((ft >= 85.0) & (ft < 100.0)).astype(float)[:, None]
    s = score_run(t, on, ft, p, 30.0).summary()
    assert (s["episodes"], s["forecast_episodes"], s["warnings"], s["true_warnings"]) == (1, 1, 1, 1)
    assert s["median_lead_s"] == 15.0


def test_a_late_warning_misses_and_a_lonely_one_is_a_false_alarm():
    t, on = _truth([100.0])
    ft = np.arange(0.0, 201.0)
    p = np.zeros((ft.size, 1))
    p[95:100] = 1.0                                       # 5 s ahead: too late for recall, but true
    p[20] = 0.9                                           # nothing follows within 30 s
    sc = score_run(t, on, ft, p, 30.0)
    s = sc.summary()
    assert (s["episodes"], s["forecast_episodes"], s["warnings"], s["true_warnings"]) == (1, 0, 2, 1)
    assert sc.false == [("", "ch0", 20.0)]
    assert abs(s["false_alarms_per_h"] - 1 / (171 / 3600)) < 1e-9     # covered: 0 .. 170 s (+1 s)


def test_brier_and_reliability_of_a_perfect_and_a_climatological_forecast():
    t, on = _truth([100.0])
    ft = np.arange(0.0, 201.0)
    lo = np.searchsorted(t, ft, side="right")
    hi = np.searchsorted(t, ft + 30.0, side="right")
    o = np.array([on[a:b, 0].any() for a, b in zip(lo, hi)], dtype=float)
    perfect = score_run(t, on, ft, o[:, None], 30.0).summary()
    assert perfect["brier"] == 0.0
    clim = score_run(t, on, ft, np.full((ft.size, 1), perfect["base_rate"]), 30.0).summary()
    assert abs(clim["brier"] - clim["brier_climatology"]) < 1e-12
    rel = reliability([0.05, 0.05, 0.95, 0.95], [0, 1, 1, 1])
    assert rel[0]["count"] == 2 and rel[0]["observed"] == 0.5 and rel[9]["observed"] == 1.0
    both = combine([score_run(t, on, ft, o[:, None], 30.0)] * 2).summary()
    assert both["episodes"] == 2 and both["pairs"] == 2 * perfect["pairs"]


def test_an_onset_soon_after_the_alarm_cleared_continues_the_episode():
    t, on = _truth([100.0, 105.0, 140.0])                 # 105: 3 s after the first cleared; 140: 33 s after
    ft = np.arange(0.0, 201.0)
    p = ((ft >= 85.0) & (ft < 100.0) | (ft >= 125.0) & (ft < 140.0)).astype(float)[:, None]
    s = score_run(t, on, ft, p, 30.0).summary()
    assert (s["episodes"], s["forecast_episodes"]) == (2, 2)
