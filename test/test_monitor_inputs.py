"""Input health: every rejection reason, hold-last-good, counts, WARN window, STALE, the sim clock."""
import math

import pytest

from rotor_twin.monitor import (
    OK,
    STALE,
    WARN,
    ClockInput,
    ScalarInput,
    SpeedInput,
    pitch_command_input,
    torque_command_input,
    wind_input,
)

MAX = 25.7 * 2 * math.pi / 60            # 2.6913 rad/s


def test_speed_rejections_hold_the_last_good_value():
    s = SpeedInput(MAX, timeout_s=1.0, recent_s=5.0)
    assert s.offer(0.0, 1.2) == (True, 1.2, "", "")
    v = s.offer(0.1, math.nan)
    assert v == (False, 1.2, "speed not a number (nan)", "nan")
    assert s.offer(0.2, math.inf).reason == "speed not a number (inf)"
    assert s.offer(0.3, -1.0) == (False, 1.2, "negative speed -1.0 rad/s", "below")
    assert s.offer(0.4, 3.1) == (False, 1.2, "absurd speed 3.1 rad/s > max 2.69 rad/s (25.7 rpm)", "above")
    assert s.offer(0.5, MAX).accepted and s.offer(0.6, 0.0).accepted   # both range ends are accepted
    assert s.value == 0.0
    assert s.counts == {"nan": 2, "below": 1, "above": 1} and s.accepted == 3


def test_speed_status_ok_warn_then_ok_again_and_stale():
    s = SpeedInput(MAX, timeout_s=1.0, recent_s=5.0)
    st = s.status(0.0)
    assert st.level == STALE and st.message == "speed: no valid value received"
    s.offer(0.0, -2.0)
    assert s.status(0.0).message == ("speed: no valid value received; 1 rejected in the last 5.0 s (1 below), "
                                     "last: negative speed -2.0 rad/s")
    for k in range(10):
        s.offer(1.0 + 0.1 * k, 1.0)
    s.offer(2.0, -1.0)
    s.offer(2.05, 9.0)
    s.offer(2.1, -1.0)
    s.offer(2.2, 1.5)
    st = s.status(2.2)                       # the -2.0 at 0.0 s is still within the last 5 s
    assert st.level == WARN
    assert st.message == ("speed: 4 rejected in the last 5.0 s (3 below, 1 above), last: negative speed -1.0 rad/s; "
                          "holding 1.5 rad/s (14.3 rpm)")
    assert st.values["value_rad_s"] == "1.5" and st.values["rejected_below"] == "3" and \
        st.values["rejected_recent"] == "4"
    assert "3 rejected" in s.status(5.05).message     # 5.05 s: the one at 0.0 s has aged out
    for k in range(60):                      # 6 s of good values: the rejections age out
        s.offer(2.3 + 0.1 * k, 1.5)
    assert s.status(8.2).level == OK and s.status(8.2).message == "speed 1.5 rad/s (14.3 rpm)"
    st = s.status(8.2 + 1.5)                 # 1.5 s without a value; timeout 1 s
    assert st.level == STALE and st.message.startswith("speed: no valid value for 1.5 s (timeout 1.0 s), holding 1.5")


def test_rejected_values_do_not_refresh_staleness():
    s = SpeedInput(MAX, timeout_s=1.0)
    s.offer(0.0, 1.0)
    for k in range(1, 20):
        s.offer(0.1 * k, -1.0)
    st = s.status(1.9)
    assert st.level == STALE and "19 rejected" in st.message


def test_time_going_backwards_restarts_the_clocks():
    s = SpeedInput(MAX, timeout_s=1.0, recent_s=5.0)
    s.offer(100.0, 1.0)
    s.offer(100.1, -1.0)
    s.offer(0.0, 5.0)                        # restarted run: the old rejection is forgotten, this one counts
    st = s.status(0.5)
    assert st.level == WARN and "1 rejected" in st.message and s.counts["below"] == 1
    assert s.status(1.5).level == STALE      # held value treated as received at 0.0 s


def test_generic_inputs():
    w = wind_input(timeout_s=2.0)
    assert w.offer(0.0, 81.0).reason == "absurd wind speed 81.0 m/s > max 80.0 m/s"
    assert w.offer(0.0, -0.5).reason == "negative wind speed -0.5 m/s"
    tq = torque_command_input(max_n_m=1.2e7, timeout_s=1.0, min_n_m=-1e6)
    assert tq.offer(0.0, -2e6).reason == "generator torque command -2000000 N m < min -1000000 N m (-1000 kN m)"
    p = pitch_command_input(-0.05, 1.5708, timeout_s=1.0)
    v = p.offer(0.0, 2.0)
    assert v.reason == "absurd pitch command 2.0 rad > max 1.57 rad (90.0 deg)" and not v.accepted
    assert p.status(0.0).level == STALE
    p.offer(0.5, 0.1)
    assert p.status(0.5).values["value_rad"] == "0.1"
    with pytest.raises(ValueError, match="range"):
        ScalarInput("x", "m", 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="timeout_s"):
        ScalarInput("x", "m", 0.0, 1.0, 0.0)


def test_clock_backwards_repeat_jump_and_restart():
    c = ClockInput(max_jump_s=1.0, timeout_s=0.5, recent_s=5.0, resync_after=3)
    assert c.status(0.0).level == STALE
    assert c.offer(0.0, 10.0).accepted
    assert c.offer(0.01, 10.01).accepted
    assert c.status(0.01).level == OK and c.status(0.01).message == "sim time 10.010 s"
    v = c.offer(0.02, 10.01)
    assert v == (False, 10.01, "sim time repeated 10.010 s", "repeat")
    v = c.offer(0.03, 9.5)
    assert v == (False, 10.01, "sim time went backwards 0.510 s (10.010 -> 9.500 s)", "backwards")
    assert not c.offer(0.04, math.nan).accepted
    assert c.offer(0.05, 10.02).accepted
    v = c.offer(0.06, 15.0)
    assert v == (True, 15.0, "sim time jumped forward 4.980 s (> 1.0 s)", "jump")
    st = c.status(0.06)
    assert st.level == WARN and "4 problems in the last 5.0 s (1 repeat, 1 backwards, 1 nan, 1 jump)" in st.message
    # a restarted clock: three increasing stamps before the last accepted one
    assert [c.offer(0.07 + 0.01 * k, 0.01 * k).accepted for k in range(3)] == [False, False, True]
    assert c.stamp_s == 0.02 and c.counts["restart"] == 1 and c.counts["backwards"] == 3
    assert c.offer(0.1, 0.03).accepted
    assert c.status(20.0).level == STALE     # nothing accepted for 19.9 s of receive time
    assert c.status(20.0).values["backwards"] == "3"


def test_clock_without_resync_keeps_rejecting():
    c = ClockInput(max_jump_s=1.0, timeout_s=1.0, resync_after=None)
    c.offer(0.0, 100.0)
    assert not any(c.offer(0.01 * k, 0.01 * k).accepted for k in range(1, 50))
