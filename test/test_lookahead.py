"""Look-ahead runs (rotor_twin.twin.lookahead, lookahead_worker) and TwinCore.snapshot / restore."""
import threading

import numpy as np
import pytest

from rotor_twin.driveline import load_wind_scenario
from rotor_twin.sim.envelope import build_envelope_tables
from rotor_twin.twin.core import TwinCore
from rotor_twin.twin.lookahead import ForecastInputs, LookAhead, LookAheadSettings
from rotor_twin.twin.lookahead_worker import LookAheadWorker

RPM = np.pi / 30.0
TICK = 10_000_000
WARN = 30e3


@pytest.fixture(scope="module")
def tables(sde24):
    return build_envelope_tables(sde24, 25.7 * RPM)


@pytest.fixture(scope="module")
def paper(sde24, spec):
    """The paper's scenario through the 0.5 ms plant-mode core: the snapshot at 18 s and every tick's
    largest |force| from there to 48 s."""
    core = TwinCore(sde24, 5e-4, 25.7 * RPM, driveline=spec, mode="plant")
    _, wind = load_wind_scenario("config/scenarios/paper_ramp.yaml")
    core.anchor(0, 0.0, 0.0)
    snap, peaks = None, []
    for k in range(1, 4801):
        out = core.advance(k * TICK, wind_m_s=(wind.at((k - 1) * 0.01), wind.at(k * 0.01)))
        if k == 1800:
            snap = core.snapshot()
        elif k > 1800:
            peaks.append(out.peak_abs_n)
    return core, wind, snap, np.array(peaks)


def _lookahead(tables, core, **kw):
    names = [f"b{i // 2 + 1}.{'xy'[i % 2]}" for i in range(tables.m)]
    return LookAhead(tables, WARN, names, LookAheadSettings(**kw), core.params)


def test_restore_puts_the_snapshot_back_bit_for_bit(sde24, spec):
    core = TwinCore(sde24, 5e-4, 25.7 * RPM, driveline=spec, mode="plant", initial_speed_rad_s=5 * RPM)
    core.advance(200 * TICK, wind_m_s=9.0)
    snap = core.snapshot()
    a = core.advance(300 * TICK, wind_m_s=11.0).forces_n.copy()
    core.restore(snap)
    assert core.t_ns == snap.t_ns
    b = core.advance(300 * TICK, wind_m_s=11.0).forces_n
    np.testing.assert_array_equal(a, b)


def test_with_the_true_wind_the_look_ahead_sees_the_exceedance_the_full_run_has(tables, paper):
    """The paper's start-up from 18 s, every member on the scenario's own wind (a wind plan): the first
    exceedance of each channel within 0.5 s of the full-resolution run's, its peak within 5 %."""
    core, wind, snap, peaks = paper
    la = _lookahead(tables, core, members=2)
    tau = np.arange(0.0, 30.01, 0.25)
    r = la.run(snap, ForecastInputs(wind_m_s=wind.at(18.0), wind_plan=(tau, wind.at(18.0 + tau))))
    true_hit = (peaks >= WARN).any(axis=0)
    assert true_hit.sum() >= 2                            # bearing 2, both axes
    np.testing.assert_array_equal(r.p_exceed == 1.0, true_hit)
    t_true = (peaks >= WARN).argmax(axis=0) * 0.01 + 0.01
    np.testing.assert_allclose(r.tte_median_s[true_hit], t_true[true_hit], atol=0.5)
    big = peaks.max(axis=0) > 10e3
    np.testing.assert_allclose(r.expected_peak_n[big], peaks.max(axis=0)[big], rtol=0.05)


def test_the_ensemble_is_deterministic_and_its_probabilities_are_fractions_of_members(tables, paper):
    core, wind, snap, _ = paper
    a, b = _lookahead(tables, core, members=8), _lookahead(tables, core, members=8)
    for la in (a, b):
        la.observe(17.0, ForecastInputs(wind.at(17.0)))
    ra, rb = (la.run(snap, ForecastInputs(wind.at(18.0))) for la in (a, b))
    np.testing.assert_array_equal(ra.p_exceed, rb.p_exceed)
    np.testing.assert_array_equal(ra.speed_rad_s, rb.speed_rad_s)
    assert np.all(np.isclose(ra.p_exceed * 8, np.round(ra.p_exceed * 8)))
    assert ra.speed_rad_s.shape == (8, 600) and np.ptp(ra.speed_rad_s[:, -1]) > 0.0    # the members differ
    assert ra.message and np.all(np.isfinite(ra.expected_peak_n))


def test_follow_mode_takes_the_speed_plan_or_the_trend(tables, sde24):
    core = TwinCore(sde24, 5e-4, 25.7 * RPM, mode="follow")
    core.advance(100 * TICK, omega_rad_s=3 * RPM)
    la = LookAhead(tables, WARN, [str(i) for i in range(tables.m)], LookAheadSettings(), None, 25.7 * RPM)
    plan = la.run(core.snapshot(), ForecastInputs(speed_plan=(np.array([0.0, 30.0]), np.array([3, 11]) * RPM)))
    trend = la.run(core.snapshot(), ForecastInputs(speed_rate_rad_s2=8 / 30 * RPM))
    np.testing.assert_allclose(plan.speed_rad_s, trend.speed_rad_s, rtol=1e-12)
    assert plan.members == 1 and plan.p_exceed.max() == 1.0          # 3 -> 11 rpm passes bearing 2's 10 rpm
    held = la.run(core.snapshot(), ForecastInputs())
    assert held.p_exceed.max() == 0.0


def test_the_worker_skips_an_offer_while_a_run_is_going_and_never_queues(tables, paper):
    core, wind, snap, _ = paper
    la = _lookahead(tables, core, members=2)
    gate = threading.Event()
    run = la.run

    def slow(*a, **k):
        gate.wait(10.0)
        return run(*a, **k)

    la.run = slow
    w = LookAheadWorker(la)
    try:
        assert w.offer(snap.t_ns, snap, ForecastInputs(8.0))
        assert not w.offer(snap.t_ns, snap, ForecastInputs(8.0))
        assert not w.offer(snap.t_ns, snap, ForecastInputs(8.0))
        assert w.poll() is None
        gate.set()
        assert w.wait_idle()
        r = w.poll()
        assert (w.offered, w.skipped, w.finished) == (3, 2, 1) and r is not None and w.poll() is None
        la.run = run
        sync = LookAheadWorker(_lookahead(tables, core, members=2), sync=True)
        assert sync.offer(snap.t_ns, snap, ForecastInputs(8.0))
        np.testing.assert_array_equal(sync.poll().speed_rad_s, r.speed_rad_s)   # thread or not: the same numbers
    finally:
        w.close()


@pytest.mark.parametrize("kw, key", [({"members": 0}, "members"), ({"step_s": 0.033}, "step_s"),
                                     ({"probability_threshold": 0.0}, "probability_threshold"),
                                     ({"horizon_s": -1.0}, "horizon_s")])
def test_bad_settings_name_the_field(kw, key):
    with pytest.raises(ValueError, match=f"^{key}: "):
        LookAheadSettings(**kw)


def test_the_cost_probe_does_the_work_it_reports():
    """tools/bench/lookahead_cost.py on a tiny case: the ticks and the runs it counts happened."""
    import json
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    r = subprocess.run([sys.executable, str(root / "tools/bench/lookahead_cost.py"), "--duration", "1.5", "--members",
                        "2", "--json"], capture_output=True, text=True, cwd=root, timeout=600)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["ticks"] == 150 and out["offered"] == 2 and out["runs"] + out["skipped"] == 2 and out["runs"] >= 1
    assert out["cpu_with"] > 0 and out["worker_cpu_per_run_ms"] > 0
