"""The live loop with the estimator on (rotor_twin.twin.loop + estimation): what it publishes, without ROS.

Reference: the filter (KalmanEstimator) run once over the same samples with the speed and angles the
twin integrated; the loop must publish exactly its estimates, stamped with the instants they refer
to, and feed the envelope, the alarm and the fatigue counter with them.
"""
import dataclasses

import numpy as np
import pytest
from helpers import small_model
from test_twin_loop import RPM, STAMP0, Sink

from rotor_twin.config.params import defaults
from rotor_twin.estimate import KalmanEstimator
from rotor_twin.twin.build import build_estimation, forecast_sources, forecast_table
from rotor_twin.twin.cache import ModelCache
from rotor_twin.twin.core import TwinCore
from rotor_twin.twin.fatigue_hook import TwinFatigue
from rotor_twin.twin.health import TwinHealth
from rotor_twin.twin.loop import LiveLoop
from rotor_twin.twin.settings import PARAMS, validate

MS = 1_000_000
DT_NS = 500_000


class EstimateSink(Sink):
    def __init__(self):
        super().__init__()
        self.estimates = []

    def estimate(self, stamp_ns, report, values):
        assert np.isfinite(report.force_std_n).all() and np.isfinite(report.amplitude_n).all()
        self.estimates.append((stamp_ns, report.t_ns, report.force_std_n.copy(), report.amplitude_n.copy(), values))


@pytest.fixture(scope="module")
def built(spec):
    model = small_model(spec, "lumped", None)
    s = validate({**defaults(PARAMS), "cache_dir": "off", "max_speed_rpm": 10.0, "estimator.enabled": True,
                  "estimator.sensors_file": "config/sensors_bearings_2_3.yaml", "estimator.grid_step_rpm": 5.0,
                  "estimator.settle_s": 0.05, "estimator.baseline_s": 1.0})
    est = build_estimation(spec, model, s, ModelCache("off"))
    speeds, amp = forecast_table(model, s.max_speed_rpm * RPM, step_rpm=1.0)
    return spec, model, s, est.tables, speeds, amp


def make_loop(built, fatigue=True, orders=None):
    from rotor_twin.twin.estimation import LiveEstimation
    spec, model, s, tables, speeds, amp = built
    s = dataclasses.replace(s, fatigue_enabled=fatigue)
    core = TwinCore(model, s.dt_s, s.max_speed_rpm * RPM)
    names = ("bearing_1", "bearing_2", "bearing_3", "bearing_4")
    health = TwinHealth(s, names, speeds, amp, forecast_orders=orders)
    sensors = [sp for sp in _sensors(spec)]
    est = LiveEstimation(tables, sensors, s, s.dt_ns, [e.name for e in spec.excitation])
    fat = TwinFatigue(spec, s, names, s.dt_s) if fatigue else None
    sink = EstimateSink()
    return LiveLoop(core, health, s, sink, fatigue=fat, stamp0_ns=STAMP0, estimation=est), sink


def _sensors(spec):
    from rotor_twin.config.sensor_file import load_sensors
    return load_sensors("config/sensors_bearings_2_3.yaml", spec)


def test_the_published_forces_are_the_estimates_stamped_with_their_instants(built):
    loop, sink = make_loop(built)
    loop.offer("speed", 8.6 * RPM, now_ns=0)
    rng = np.random.default_rng(1)
    y = 1e-4 * rng.standard_normal((1200, 4))
    first = 20 * MS                                   # the sensors start 20 ms after the twin
    names = [sp.name for sp in _sensors(built[0])]
    times = []
    for k in range(1, 71):                            # 0.7 s of 100 Hz ticks, 50 ms batches on time
        now = k * 10 * MS
        if now >= first + 50 * MS and (now - first) % (50 * MS) == 0:
            b = (now - first) // (50 * MS) - 1
            for i, name in enumerate(names):
                loop.offer_samples(name, STAMP0 + first + b * 50 * MS, DT_NS * np.arange(100),
                                   y[100 * b:100 * b + 100, i], now_ns=now)
        loop.tick(now, now)
        loop.finish(now)
        times.append(now)
    assert sink.outputs and all(np.isfinite(o[1]).all() for o in sink.outputs)
    stamps = [o[0] for o in sink.outputs]
    delay = loop.estimation.delay_ns
    assert stamps[0] == STAMP0 + first + (80 * MS - delay - first) // DT_NS * DT_NS   # nothing before the first sample
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert [e[0] for e in sink.estimates] == stamps and all(e[1] + STAMP0 == e[0] for e in sink.estimates)
    # the reference: one filter over the samples the loop had by each step, with the twin's speed and angles
    k_end = (stamps[-1] - STAMP0 - first) // DT_NS + 1
    t = first + DT_NS * np.arange(k_end)
    hist = loop.core.history
    omega, theta = hist.at(t)
    yy = np.full((k_end, 4), np.nan)
    n_have = min(len(y), (loop.core.t_ns - first) // (50 * MS) * 100)
    yy[:min(n_have, k_end)] = y[:min(n_have, k_end)]
    ref = KalmanEstimator(built[3], "steady", omega[0], theta[0], settle_steps=100).run(omega, theta, yy)
    rows = (np.array(stamps) - STAMP0 - first) // DT_NS
    assert np.array_equal(np.array([o[1] for o in sink.outputs]), ref.forces_n[rows])
    np.testing.assert_array_equal(sink.estimates[-1][2], ref.force_std_n[rows[-1]])
    assert loop.fatigue.monitor is not None and sink.estimates[-1][4][1] == k_end       # steps filtered
    rows = {name: level for name, level, _, _ in loop.statuses(0)}
    assert "rotor_twin: model fit" in rows and "rotor_twin: sensor bearing_2_ax" in rows


def test_without_samples_nothing_is_published_and_the_estimator_says_why(built):
    loop, sink = make_loop(built, fatigue=False)
    loop.offer("speed", 8.6 * RPM, now_ns=0)
    for k in range(1, 21):
        loop.tick(k * 10 * MS, k * 10 * MS)
    assert sink.outputs == [] and len(sink.acks) == 2                # twin/status goes on
    name, level, message, _ = next(st for st in loop.statuses(0) if st[0].endswith("estimator"))
    assert level == 1 and "waiting for the first sensor sample" in message


def test_the_forecast_follows_the_identified_excitation_amplitude(built):
    """The forecast's steady table is linear in the excitation force: scaled by the identified amplitude
    factor (one source here: the table x factor), rebuilt only past FORECAST_RESCALE, and the loop feeds it
    the estimator's factor."""
    from rotor_twin.twin.health import FORECAST_RESCALE
    spec, model, s, tables, speeds, amp = built
    orders = forecast_sources(model, s.max_speed_rpm * RPM, step_rpm=1.0)
    assert orders[0].shape == (len(speeds), 1, amp.shape[1]) and list(orders[1]) == [0]
    np.testing.assert_allclose(orders[0][:, 0, :], amp, rtol=1e-12)        # one source: its share is the table
    j = int(np.argmin(np.abs(speeds - 9.0 * RPM)))
    warn = 1.15 * float(amp[j].max())                                       # above the nominal, below x 1.3
    s_warn = dataclasses.replace(s, alarm_warn_force_n=(warn,), alarm_error_force_n=(2 * warn,))
    health = TwinHealth(s_warn, ("bearing_1", "bearing_2", "bearing_3", "bearing_4"), speeds, amp,
                        forecast_orders=orders)
    assert health.forecast.update(0.0, speeds[j]).values["already_above"] == ""
    health.scale_forecast(np.array([1.3]))
    np.testing.assert_allclose(health.forecast.amplitude_n, 1.3 * amp, rtol=1e-12)
    assert health.forecast.update(0.1, speeds[j]).values["already_above"] != ""
    table = health.forecast
    health.scale_forecast(np.array([1.3 * (1 + 0.5 * FORECAST_RESCALE)]))   # within the tolerance: kept
    assert health.forecast is table
    health.scale_forecast(np.array([1.0]))
    np.testing.assert_allclose(health.forecast.amplitude_n, amp, rtol=1e-12)
    # the loop hands the estimator's identified factor on
    loop, sink = make_loop(built, fatigue=False, orders=orders)
    loop.offer("speed", 8.6 * RPM, now_ns=0)
    y = 1e-4 * np.random.default_rng(2).standard_normal((2000, 4))
    names = [sp.name for sp in _sensors(spec)]
    for k in range(1, 101):
        now = k * 10 * MS
        if now % (50 * MS) == 0:
            b = now // (50 * MS) - 1
            for i, name in enumerate(names):
                loop.offer_samples(name, STAMP0 + b * 50 * MS, DT_NS * np.arange(100), y[100 * b:100 * b + 100, i],
                                   now_ns=now)
        loop.tick(now, now)
    f = loop.health.forecast_scale               # noise only: the identified factor falls far below the nominal 1
    assert f is not None and 0 <= f[0] < 0.1 and loop._report.amplitude_factor[0] < 0.1, f
    np.testing.assert_allclose(loop.health.forecast.amplitude_n, f[0] * amp, rtol=1e-12)
