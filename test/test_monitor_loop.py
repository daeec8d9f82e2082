"""Loop health: achieved rate, late percentage, work percentiles, sim lag, stall, STALE."""
import math

import pytest

from rotor_twin.monitor import ERROR, OK, STALE, WARN, LoopHealth


def run(lh, n, late=(), work_us=None, sim_step_s=0.01, t0=0.0, k0=0):
    """n ticks at 100 Hz of wall time; sim advances sim_step_s per tick."""
    for k in range(k0, k0 + n):
        w = 1e-6 * (work_us(k) if work_us else 100.0)
        lh.tick(t0 + 0.01 * k, sim_step_s * k, w, 1, k in late)


def test_rate_late_percentage_and_work_percentiles():
    lh = LoopHealth(100.0, 1.0)
    assert lh.status().level == STALE
    run(lh, 100, late={10, 20}, work_us=lambda k: k + 1)      # work 1..100 us
    st = lh.status()
    v = st.values
    # 100 ticks in (-0.01, 0.99] s: (100 - 1) / 0.99 s = 100 Hz
    assert float(v["rate_hz"]) == pytest.approx(100.0, rel=1e-9)
    assert (v["ticks"], v["late"], v["late_pct"]) == ("100", "2", "2")
    # linear interpolation between order statistics: p50 at rank 49.5 -> 50.5 us; p99 at rank 98.01 -> 99.01 us
    assert float(v["work_p50_us"]) == pytest.approx(50.5)
    assert float(v["work_p99_us"]) == pytest.approx(99.01)
    assert v["work_max_us"] == "100"
    assert st.level == WARN and st.message.startswith("2.0 % late ticks > 1.0 %; 100.0 Hz (target 100 Hz), 2 late")
    # one more second with one late tick: the window holds ticks 100..199, 1 % is not more than 1 %
    run(lh, 100, late={150}, k0=100)
    st = lh.status()
    assert (st.values["late"], st.values["late_pct"]) == ("1", "1") and st.level == OK
    assert lh.total_ticks == 200 and lh.total_late == 3


def test_p99_work_above_the_period_warns():
    lh = LoopHealth(100.0, 1.0)
    run(lh, 100, work_us=lambda k: 12000.0 if k in (3, 50) else 500.0)
    st = lh.status()      # sorted work: ..., 500, 12000, 12000 -> p99 = 12000 us > 10000 us
    assert st.level == WARN and "p99 work 12000 us > period 10000 us" in st.message


def test_lag_error_when_sim_falls_behind_and_ok_after_catching_up():
    lh = LoopHealth(100.0, 1.0)
    run(lh, 20, sim_step_s=0.005)             # tick k: wall 0.01 k, sim 0.005 k, lag 0.005 k
    assert lh.lag_s == pytest.approx(0.095)
    assert lh.status().level == OK
    run(lh, 2, sim_step_s=0.005, k0=20)       # k = 21: lag 0.105 s > 10 periods
    st = lh.status()
    assert st.level == ERROR and st.message.startswith("loop cannot keep up: sim time 0.105 s (10.5 periods) behind")
    lh.tick(0.22, 0.22, 1e-4, 12, False)      # caught up with 12 steps in one tick
    assert lh.lag_s == pytest.approx(0.0, abs=1e-12) and lh.status().level == OK
    lh.tick(0.23, 5.0, 1e-4, 1, False)        # a skip ahead becomes the new alignment
    lh.tick(0.24, 5.01, 1e-4, 1, False)
    assert lh.lag_s == pytest.approx(0.0, abs=1e-12)
    assert lh.status().values["steps_max"] == "12"


def test_lag_not_measured_without_real_time_pacing_and_restart():
    lh = LoopHealth(100.0, 1.0, real_time_factor=None)
    run(lh, 50, sim_step_s=0.001)
    assert math.isnan(lh.lag_s) and lh.status().level == OK and "lag" not in lh.status().message
    lh = LoopHealth(100.0, 1.0)
    run(lh, 10, sim_step_s=0.01)
    lh.tick(0.10, 0.0, 1e-4, 1, False)        # sim time restarted: lag measured afresh
    lh.tick(0.11, 0.01, 1e-4, 1, False)
    assert lh.lag_s == pytest.approx(0.0, abs=1e-12)


def test_stall_and_window_eviction():
    lh = LoopHealth(100.0, 1.0)
    run(lh, 100)
    st = lh.status(1.5)                       # asked 0.51 s (51 periods) after the last tick
    assert st.level == ERROR and st.message.startswith("loop stalled: no tick for 0.51 s (51.0 periods)")
    assert st.values["ticks"] == "49"         # ticks at 0.51 .. 0.99 s are within (0.5, 1.5]
    assert lh.status(0.99 + 0.05).level == OK   # 5 periods after the last tick: not yet stalled
    with pytest.raises(ValueError, match="rate_hz"):
        LoopHealth(0.0, 1.0)
