"""The live fatigue monitor: run DEL as offline, damage across a restart, corrupt and missing
state files, window DEL and damage rate of a steady sine (closed form), levels."""
import json

import numpy as np
import pytest

from rotor_twin.config.fatigue import FatigueSpec, SNCurveSpec
from rotor_twin.fatigue.offline import run_fatigue_of_series
from rotor_twin.fatigue.online import QUANTITIES, FatigueMonitor, FatigueSettings
from rotor_twin.monitor import ERROR, OK, WARN

NAMES = ("bearing_1", "bearing_2")
SPEC = FatigueSpec(1.0, (SNCurveSpec(4.0, 1e6, 2e6), SNCurveSpec(3.0, 5e5, 1e7)))
DT = 1e-3


def signal(t):
    """Four channels: noisy, modulated 36 Hz forces [N]."""
    rng = np.random.default_rng(5)
    base = np.sin(2 * np.pi * 36 * t)[:, None] * (2e4 + 1e4 * np.sin(0.2 * t))[:, None]
    return base * np.array([1.0, 0.8, 0.5, 1.2]) + 500 * rng.normal(size=(t.size, 4))


def feed(mon, y, t0=0.0, per_tick=10):
    for a in range(0, y.shape[0], per_tick):
        mon.update(t0 + (a + per_tick) * DT, y[a:a + per_tick])


def test_run_del_equals_the_offline_del_of_the_same_series():
    t = np.arange(20000) * DT
    y = signal(t)
    mon = FatigueMonitor(NAMES, SPEC, FatigueSettings(window_s=5.0, blocks=5), DT)
    feed(mon, y)
    r = mon.report()
    assert r.run_s == pytest.approx(20.0)
    ref = run_fatigue_of_series(SPEC, y, 20.0)
    got = r.del_run_n.reshape(2, 2)
    np.testing.assert_allclose(got, [[b["del_fx_n"], b["del_fy_n"]] for b in ref], rtol=1e-12)
    np.testing.assert_allclose(r.damage.reshape(2, 2), [[b["damage_fx"], b["damage_fy"]] for b in ref], rtol=1e-12)
    assert r.values.shape == (len(QUANTITIES), 4) and np.all(np.isfinite(r.values[:4]))


def test_flat_ticks_are_skipped_without_changing_any_figure():
    """A twin at rest (or holding a value) feeds ticks of identical samples; the monitor skips them,
    and its run and window figures equal those of a counter fed every sample (here: plateaus of
    whole ticks, at zero and at other values, with a window boundary inside a plateau)."""
    t = np.arange(20000) * DT
    y = signal(t)
    y[4000:6000] = 0.0                                  # at rest across the 5 s block boundary
    y[9000:12000] = y[8999]                             # holding a value across the 10 s boundary
    y[15000:15003] = np.nan                             # a gap: skipped by the counter itself
    mon = FatigueMonitor(NAMES, SPEC, FatigueSettings(window_s=5.0, blocks=5), DT)
    flat, skipped = mon._flat, []
    mon._flat = lambda steps: skipped.append(flat(steps)) or skipped[-1]
    feed(mon, y)
    assert sum(skipped) >= 450                          # the shortcut was taken (500 flat ticks of 2000)
    r = mon.report()
    ref = run_fatigue_of_series(SPEC, y, 20.0)
    np.testing.assert_allclose(r.del_run_n.reshape(2, 2), [[b["del_fx_n"], b["del_fy_n"]] for b in ref], rtol=1e-12)
    mon_all = FatigueMonitor(NAMES, SPEC, FatigueSettings(window_s=5.0, blocks=5), DT)
    mon_all._flat = lambda steps: False                 # the same monitor feeding every sample
    feed(mon_all, y)
    np.testing.assert_array_equal(mon_all.report().values, r.values)


def test_damage_persists_across_a_restart(tmp_path):
    t = np.arange(30000) * DT
    y = signal(t)
    path = tmp_path / "fatigue.json"
    settings = FatigueSettings(window_s=5.0, blocks=5, state_file=str(path), save_period_s=1.0)
    a = FatigueMonitor(NAMES, SPEC, settings, DT)
    assert a.statuses()[-1][1] == WARN and "no state file" in a.statuses()[-1][2]
    feed(a, y[:12000])
    assert a.save() and path.exists()
    b = FatigueMonitor(NAMES, SPEC, settings, DT)                  # the restart
    level, message = b.store.status()
    assert level == OK and "restored" in message
    feed(b, y[12000:], t0=500.0)                               # another clock: only durations matter
    whole = FatigueMonitor(NAMES, SPEC, FatigueSettings(window_s=5.0, blocks=5), DT)
    feed(whole, y)
    np.testing.assert_allclose(b.report().damage, whole.report().damage, rtol=1e-12)
    assert b.operating_s == pytest.approx(30.0)
    assert b.report().run_s == pytest.approx(18.0)             # the run figures cover this run only
    assert b.report().damage[0] > a.report().damage[0] > 0


@pytest.mark.parametrize("content", ["{not json", json.dumps({"format": "something else"}),
                                     json.dumps({"format": "rotor_twin.fatigue_state", "version": 1,
                                                 "channels": ["x"], "wohler_m": [4.0], "operating_s": 1.0,
                                                 "counter": {}}),
                                     json.dumps({"format": "rotor_twin.fatigue_state", "version": 1,
                                                 "channels": [f"bearing_{b}.{a}" for b in (1, 2) for a in ("fx", "fy")],
                                                 "wohler_m": [4.0, 4.0, 3.0, 3.0], "operating_s": 1.0,
                                                 "counter": {"stack": [[1.0]] * 4, "cand": [0.0] * 4,
                                                             "cand_open": [0] * 4, "direction": [0] * 4,
                                                             "started": [1] * 4, "sums": [1.0, "x", 1.0, 1.0]}})])
def test_a_corrupt_state_file_is_reported_kept_and_not_silently_reset(tmp_path, content):
    path = tmp_path / "fatigue.json"
    path.write_text(content)
    mon = FatigueMonitor(NAMES, SPEC, FatigueSettings(state_file=str(path)))
    name, level, message, values = mon.statuses()[-1]
    assert name == "rotor_twin: fatigue state" and level == ERROR
    assert str(path) in message and "unusable" in message and "restarted from 0" in message
    kept = tmp_path / "fatigue.json.corrupt-1"
    assert kept.read_text() == content and values["moved_to"] == str(kept)
    feed(mon, signal(np.arange(2000) * DT))
    assert mon.save() and json.loads(path.read_text())["format"] == "rotor_twin.fatigue_state"
    assert mon.statuses()[-1][1] == ERROR               # the lost history stays reported
    assert kept.read_text() == content


def test_a_state_file_that_cannot_be_written_is_an_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    mon = FatigueMonitor(NAMES, SPEC, FatigueSettings(state_file=str(blocker / "sub" / "f.json")))
    feed(mon, signal(np.arange(100) * DT))
    assert not mon.save()
    assert mon.statuses()[-1][1] == ERROR and "cannot write" in mon.statuses()[-1][2]


def test_window_del_and_damage_rate_of_a_steady_sine_are_the_closed_form():
    """A 36 Hz cosine of amplitude A sampled on its peaks: over a window T_w, 36 T_w cycles of
    range 2A: DEL = 2A (36 T_w / T_w)^(1/m), rate = 36 x 3600 / N(2A) per hour.  Each block boundary
    cuts at most one cycle (counted as two smaller half cycles), which bounds the error of the
    sums by (blocks + 1) / (36 T_w)."""
    amp, f = 2e4, 36.0
    t = np.arange(int(60.0 / DT)) * (1.0 / (f * 40))          # sampled at 1440 Hz
    y = np.tile(amp * np.cos(2 * np.pi * f * t)[:, None], (1, 4))
    mon = FatigueMonitor(NAMES, SPEC, FatigueSettings(window_s=10.0, blocks=5))
    step = 1.0 / (f * 40)
    for a in range(0, t.size, 144):                            # 0.1 s ticks
        mon.update((a + 144) * step, y[a:a + 144])
    r = mon.report()
    assert 8.0 <= r.window_covered_s <= 10.0
    bound = 6 / (f * r.window_covered_s)
    for b, c in enumerate(SPEC.sn_curves):
        m = c.wohler_m
        assert r.del_window_n[2 * b] == pytest.approx(2 * amp * f ** (1 / m), rel=bound / m)
        assert r.del_window_n[2 * b] <= 2 * amp * f ** (1 / m) * (1 + 1e-12)
        rate = f * 3600 / (c.n_ref_cycles * (c.s_ref_n / (2 * amp)) ** m)
        assert r.damage_rate_1_h[2 * b] == pytest.approx(rate, rel=bound)
        assert r.remaining_life_h[2 * b] == pytest.approx((1 - r.damage[2 * b]) / r.damage_rate_1_h[2 * b])


def test_levels_follow_the_remaining_life_thresholds():
    y = np.tile(2e4 * np.cos(2 * np.pi * 36 * np.arange(20000) * DT)[:, None], (1, 4))
    mon = FatigueMonitor(NAMES, SPEC, FatigueSettings(window_s=5.0, blocks=5))
    feed(mon, y)
    life = mon.report().remaining_life_h
    b1, b2 = float(min(life[:2])), float(min(life[2:]))
    for warn, error, expect in ((b1 / 2, b1 / 4, OK), (b1 * 2, b1 / 2, WARN), (b1 * 4, b1 * 2, ERROR)):
        mon.settings = FatigueSettings(window_s=5.0, blocks=5, warn_remaining_life_h=warn,
                                       error_remaining_life_h=error)
        assert mon.statuses()[0][1] == expect
    assert "h left at the current rate" in mon.statuses()[0][2] and b2 > 0
    quiet = FatigueMonitor(NAMES, SPEC, FatigueSettings())
    feed(quiet, np.zeros((100, 4)))
    assert quiet.statuses()[0][1] == OK and "no damage accumulating" in quiet.statuses()[0][2]
    assert np.all(np.isinf(quiet.report().remaining_life_h)) and not np.any(np.isnan(quiet.report().values))


def test_twin_hook_reports_on_the_publish_grid_and_the_run_end():
    from types import SimpleNamespace

    from rotor_twin.config import load_model
    from rotor_twin.resources import config_path
    from rotor_twin.twin.fatigue_hook import TwinFatigue
    from rotor_twin.twin.settings import validate
    spec = load_model(config_path("turbine_10mw.yaml"))
    hook = TwinFatigue(spec, validate({"fatigue.publish_rate_hz": 2.0}), [f"bearing_{i}" for i in range(1, 5)], 1e-3)
    y = np.tile(signal(np.arange(10000) * DT), (1, 2))       # 8 channels
    due = []
    for k in range(1, 1001):                                   # 10 s of 10 ms ticks
        out = SimpleNamespace(t_s=k * 0.01, step_forces_n=y[10 * (k - 1):10 * k], at_rest=False)
        if hook.after_tick(out) is not None:
            due.append(round(out.t_s, 6))
    assert due == [0.5 * i for i in range(1, 21)]              # every 0.5 s, the last at the run's end
    assert hook.monitor.report().run_s == pytest.approx(10.0)
    back = SimpleNamespace(t_s=0.01, step_forces_n=y[:10], at_rest=False)
    assert hook.after_tick(back) is not None   # clock went back
