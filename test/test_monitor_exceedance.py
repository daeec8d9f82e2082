"""Exceedance alarm: a scripted force profile through warn and error with hysteresis and delays,
OK -> ERROR jumps, values exactly at the limits, NaN, bearing summaries.

Limits used throughout: warn 30 kN, error 40 kN, hysteresis 0.1, so WARN clears below 27 kN and
ERROR below 36 kN.  Times are multiples of 0.25 s, exact in binary, so the delays compare exactly.
"""
import math

import numpy as np
import pytest

from rotor_twin.monitor import ERROR, OK, STALE, WARN, ExceedanceAlarm, ExceedanceSettings

KN = 1e3


def alarm(on=0.5, off=1.0, names=("bearing_2.fy",)):
    s = ExceedanceSettings(warn_n=30 * KN, error_n=40 * KN, hysteresis=0.1, on_delay_s=on, off_delay_s=off)
    return ExceedanceAlarm(s, names)


def run(a, profile):
    """Feed (t, kN) pairs to a one-channel alarm; return the level after each."""
    return [a.update(t, [f * KN])[0].level for t, f in profile]


def test_ramp_hold_dip_within_band_and_drop_with_delays():
    a = alarm(on=0.5, off=1.0)
    script = [
        # t     kN     level   why
        (0.00, 20.0, OK),
        (0.25, 25.0, OK),
        (0.50, 30.0, OK),      # exactly at warn: counts as reaching it; on-delay starts
        (0.75, 32.0, OK),      # 0.25 s of 0.5 s
        (1.00, 35.0, WARN),    # 0.5 s above warn
        (1.25, 40.0, WARN),    # exactly at error: on-delay starts
        (1.50, 42.0, WARN),
        (1.75, 44.0, ERROR),   # 0.5 s above error
        (2.00, 44.0, ERROR),   # hold
        (2.25, 44.0, ERROR),
        (2.50, 37.0, ERROR),   # dip into the band [36, 40) kN: must not clear
        (2.75, 36.0, ERROR),   # exactly at the clear threshold: still not below it
        (3.00, 36.5, ERROR),
        (3.50, 36.5, ERROR),
        (4.00, 36.5, ERROR),   # 1.5 s in the band, longer than the off-delay: still ERROR
        (4.25, 35.0, ERROR),   # below 36 kN: off-delay starts
        (4.50, 35.0, ERROR),
        (5.00, 35.0, ERROR),   # 0.75 s of 1.0 s
        (5.25, 35.0, WARN),    # 1.0 s below 36 kN; 35 kN is above warn, so WARN
        (5.50, 28.0, WARN),    # below warn but inside its band [27, 30) kN
        (6.50, 28.0, WARN),
        (6.75, 20.0, WARN),    # below 27 kN: off-delay starts
        (7.50, 20.0, WARN),    # 0.75 s
        (7.75, 20.0, OK),      # 1.0 s below 27 kN
    ]
    got = run(a, [(t, f) for t, f, _ in script])
    assert got == [lv for _, _, lv in script]


def test_an_interrupted_rise_starts_its_on_delay_again():
    a = alarm(on=0.5, off=1.0)
    assert run(a, [(0.0, 31.0), (0.25, 29.0), (0.5, 31.0), (0.75, 31.0), (1.0, 31.0)]) == [OK, OK, OK, OK, WARN]


def test_margins_and_values():
    a = alarm(on=0.0, off=0.0)
    r = a.update(0.0, [25 * KN])[0]
    assert r.level == OK
    assert r.values == {"value_n": "25000", "warn_n": "30000", "error_n": "40000", "margin_n": "5000",
                        "margin_pct": "16.6667"}                  # 5 kN of 30 kN
    assert r.message == "bearing_2.fy 25.0 kN, 5.0 kN (17 %) below warn limit 30.0 kN"
    r = a.update(0.25, [34 * KN])[0]                               # WARN: the next limit up is error
    assert (r.level, r.values["margin_n"], r.values["margin_pct"]) == (WARN, "6000", "15")
    r = a.update(0.5, [44 * KN])[0]
    assert (r.level, r.values["margin_n"], r.values["margin_pct"]) == (ERROR, "-4000", "-10")
    assert r.message == "bearing_2.fy 44.0 kN at or above error limit 40.0 kN"
    r = a.update(0.75, [38 * KN])[0]
    assert r.level == ERROR and r.message == "bearing_2.fy 38.0 kN, ERROR held until below 36.0 kN"


def test_value_exactly_at_the_limits_without_delays():
    a = alarm(on=0.0, off=0.0)
    assert run(a, [(0.0, 29.999), (0.25, 30.0), (0.5, 39.999), (0.75, 40.0), (1.0, 36.0), (1.25, 35.999)]) == \
        [OK, WARN, WARN, ERROR, ERROR, WARN]


def test_jump_straight_from_ok_to_error_and_back_respects_both_delays():
    a = alarm(on=0.5, off=1.0)
    profile = [(0.0, 0.0), (0.25, 50.0), (0.5, 50.0), (0.75, 50.0), (1.0, 0.0), (1.25, 0.0), (1.5, 0.0),
               (1.75, 0.0), (2.0, 0.0)]
    # up at 0.25 + 0.5 = 0.75 s without passing WARN; down at 1.0 + 1.0 = 2.0 s without passing WARN
    assert run(a, profile) == [OK, OK, OK, ERROR, ERROR, ERROR, ERROR, ERROR, OK]


def test_nan_never_raises_never_clears_and_is_reported():
    a = alarm(on=0.5, off=1.0)
    assert run(a, [(0.0, 35.0), (0.25, math.nan), (0.5, 35.0), (0.75, 35.0)]) == [OK, OK, OK, OK]
    r = a.update(1.0, [35 * KN])[0]          # the rise restarted at 0.5 s, after the NaN
    assert r.level == WARN
    r = a.update(1.25, [math.nan])[0]
    assert r.level == WARN and r.values["value_n"] == "nan" and r.values["margin_n"] == "nan"
    assert r.message == "bearing_2.fy value is not a number; level held at WARN"
    assert run(a, [(1.5 + 0.25 * k, math.nan) for k in range(8)]) == [WARN] * 8   # 2 s of NaN: no clear
    assert a.nan_count == [10]                  # 0.25 s, 1.25 s and the eight above
    a2 = alarm(on=0.0, off=0.0)
    assert run(a2, [(0.0, math.nan), (0.25, 50.0), (0.5, math.nan), (0.75, 0.0)]) == [OK, ERROR, ERROR, OK]


def test_time_going_backwards_restarts_pending_timers_but_keeps_levels():
    a = alarm(on=0.5, off=1.0)
    assert run(a, [(10.0, 35.0), (10.5, 35.0), (10.75, 20.0)]) == [OK, WARN, WARN]
    # the clear pending since 10.75 s restarts at 0.0 s
    assert run(a, [(0.0, 20.0), (0.75, 20.0), (1.0, 20.0)]) == [WARN, WARN, OK]


def test_per_channel_limits_and_bearing_summary():
    s = ExceedanceSettings(warn_n=[30 * KN, 30 * KN, 20 * KN, 20 * KN], error_n=40 * KN, hysteresis=0.1)
    names = ["bearing_1.fx", "bearing_1.fy", "bearing_2.fx", "bearing_2.fy"]
    a = ExceedanceAlarm(s, names)
    assert [r.level for r in a.summary()] == [STALE, STALE]
    alarms = a.update(0.0, [10 * KN, 35 * KN, 5 * KN, 18 * KN])
    assert [r.level for r in alarms] == [OK, WARN, OK, OK]
    b1, b2 = a.summary()
    assert b1.level == WARN and b1.message.startswith("bearing_1.fy 35.0 kN at or above warn limit 30.0 kN")
    assert b1.values["fx.value_n"] == "10000" and b1.values["fy.margin_n"] == "5000"   # 40 - 35 kN
    assert b2.level == OK and b2.message.startswith("bearing_2.fy 18.0 kN, 2.0 kN (10 %)")   # closer to its limit
    named = a.summary(["main bearing", "rear bearing"])
    assert named[0].message.startswith("main bearing: bearing_1.fy")
    with pytest.raises(ValueError, match="3 bearing names"):
        a.summary(["a", "b", "c"])


def test_settings_are_validated():
    with pytest.raises(ValueError, match="error_n"):
        ExceedanceSettings(warn_n=30.0, error_n=20.0)
    with pytest.raises(ValueError, match="hysteresis"):
        ExceedanceSettings(warn_n=30.0, error_n=40.0, hysteresis=1.0)
    with pytest.raises(ValueError, match="on_delay_s"):
        ExceedanceSettings(warn_n=30.0, error_n=40.0, on_delay_s=-1.0)
    with pytest.raises(ValueError, match="fit 3 channels"):
        ExceedanceAlarm(ExceedanceSettings(warn_n=[1.0, 2.0], error_n=3.0), ["a", "b", "c"])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_repeated_values_skip_nothing_that_matters(seed):
    """Repeated values with no delay running skip the per-channel loop; levels, timers and results
    are those of the full loop (the reference forgets the last values, so it always runs it)."""
    rng = np.random.default_rng(seed)
    n = 4
    names = [f"bearing_{i // 2 + 1}.{'fx' if i % 2 == 0 else 'fy'}" for i in range(n)]
    warn, err = np.array([30.0, 30.0, 25.0, 25.0]) * KN, np.array([45.0, 45.0, 40.0, 40.0]) * KN
    s = ExceedanceSettings(warn, err, 0.1, 0.3, 0.6)
    fast, ref = ExceedanceAlarm(s, names), ExceedanceAlarm(s, names)
    t, vals = 0.0, np.zeros(n)
    for _ in range(4000):
        t += 0.05 if rng.random() > 0.003 else -2.0          # now and then the clock goes back
        if rng.random() < 0.1:
            vals = rng.choice([0.0, 20.0, 28.0, 32.0, 44.0, 50.0, math.nan], size=n) * KN
        fast.observe(t, vals)
        ref._vals = None
        ref.observe(t, vals)
        np.testing.assert_array_equal(fast.levels, ref.levels)
        assert (fast._up_w, fast._up_e, fast._dn_w, fast._dn_e) == (ref._up_w, ref._up_e, ref._dn_w, ref._dn_e)
        assert fast.nan_count == ref.nan_count
    assert [a.message for a in fast.alarms] == [a.message for a in ref.alarms]
