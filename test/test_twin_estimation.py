"""rotor_twin.twin.estimation: the live estimator's sample rules, fixed lag and health, without ROS.

The reference is the filter itself run once over the same samples on the same grid (what
``rotor-twin estimate`` does offline): the live estimator, fed the samples in batches, late and out
of order within the delay, must give the same estimates bit for bit.
"""
import numpy as np
import pytest
from estimate_util import TwoDofPlant, simulate_linear

from rotor_twin.config.sensors import SensorSpec
from rotor_twin.estimate import KalmanEstimator, NoiseSettings, build_tables, speed_grid
from rotor_twin.estimate.thresholds import OK, STALE
from rotor_twin.twin.core import StepHistory
from rotor_twin.twin.estimation import QUANTITY_LIMITS, LiveEstimation
from rotor_twin.twin.settings import validate

DT_NS = 1_000_000                          # 1 kHz
TWO_PI = 2 * np.pi
OMEGA = TWO_PI * 3.0                       # 3 rev/s: the force at the x mode's 3 Hz
T0 = 5_000_000_000                         # the twin's time of the first sample (any epoch)


@pytest.fixture(scope="module")
def tables():
    noise = NoiseSettings(model_error=0.01, amplitude_walk_per_sqrt_s=0.01, identify_max_std=1.0)
    return build_tables(TwoDofPlant(), DT_NS * 1e-9, speed_grid(TWO_PI * 2.0, TWO_PI * 4.0, TWO_PI * 0.5), noise)


@pytest.fixture(scope="module")
def run(tables):
    """2 s of samples of the filter's own model at a held speed."""
    rng = np.random.default_rng(3)
    z0 = np.r_[np.zeros(4), 1.2, 0.3]
    _, y = simulate_linear(tables, OMEGA, 2000, z0, rng)
    return y


def sensors():
    return [SensorSpec(n, 0.0, a, "acceleration", 1e-2, 1e9 / DT_NS) for n, a in (("ax", "x"), ("ay", "y"))]


def make(tables, **params):
    s = validate({"estimator.enabled": True, "dt_s": DT_NS * 1e-9, "estimator.settle_s": 0.0,
                  "estimator.baseline_s": 1.0, **params})
    est = LiveEstimation(tables, sensors(), s, DT_NS, ["pull"])
    hist = StepHistory(10 ** 5, DT_NS)              # longer than the twin keeps: the reference reads its angles
    return est, hist


def step_to(est, hist, t_ns):
    """The twin integrates at the held speed up to ``t_ns``; the estimator filters what is due."""
    end = hist.end_ns if hist.n else T0 - 10 * DT_NS
    k = (t_ns - end) // DT_NS
    if k > 0:
        th = 0.0 if hist.n == 0 else (hist.at([end - DT_NS])[1][0] + OMEGA * DT_NS * 1e-9)
        hist.add_held(end, int(k), OMEGA, th)
    return est.advance(hist, t_ns)


def reference(tables, y, hist):
    """The filter run once over all samples, with the speed and angles the twin took (``rotor-twin estimate``'s way)."""
    omega, theta = hist.at(T0 + DT_NS * np.arange(len(y)))
    return KalmanEstimator(tables, "steady", omega[0], theta[0]).run(omega, theta, y)


def feed(est, hist, y, order, batch=50, tick=10, late_s=None):
    """Offer batches of ``batch`` samples in ``order`` (batch numbers) when the twin reaches their last
    sample's time; ticks every ``tick`` samples; returns the filtered steps' forces by grid step."""
    forces = {}
    n_batches = len(y) // batch
    due = {b: T0 + ((b + 1) * batch - 1) * DT_NS for b in range(n_batches)}
    pending = list(order)
    t = T0
    while t <= T0 + len(y) * DT_NS + est.delay_ns + 10 * DT_NS:
        while pending and due[pending[0]] <= t:
            b = pending.pop(0)
            a = b * batch
            for i, name in enumerate(("ax", "ay")):
                est.offer(name, T0 + a * DT_NS, DT_NS * np.arange(batch), y[a:a + batch, i], t)
        st = step_to(est, hist, t)
        if st is not None:
            for tk, f in zip(st.t_ns, st.forces_n):
                forces[(tk - T0) // DT_NS] = f
        t += tick * DT_NS
    return forces


def test_the_live_estimate_is_the_offline_one_with_batches_out_of_order_within_the_delay(tables, run):
    y = run[:1000]
    est, hist = make(tables, **{"estimator.delay_s": 0.12})
    order = list(range(20))
    order[3], order[4] = order[4], order[3]          # batch 4 before batch 3: 50 ms late, within 120 ms
    forces = feed(est, hist, y, order)
    ref = reference(tables, y, hist)
    got = np.array([forces[k] for k in range(len(y) - 120)])
    assert np.array_equal(got, ref.forces_n[:len(got)])
    assert est.sensors[0].out_of_order == 1 and est.sensors[0].counts["late"] == 0


def test_samples_up_to_the_delay_before_the_first_one_are_used_and_the_filter_starts_at_the_earliest(tables, run):
    """The first sample's grace: batch 1 arrives first, batch 0 (50 ms earlier) right after it."""
    y = run[:1000]
    est, hist = make(tables, **{"estimator.delay_s": 0.12})
    order = [1, 0, *range(2, 20)]
    forces = feed(est, hist, y, order)
    ref = reference(tables, y, hist)
    got = np.array([forces[k] for k in range(len(y) - 120)])
    assert np.array_equal(got, ref.forces_n[:len(got)])              # as if batch 0 had come first
    assert est.start_ns == T0 and all(s.counts["late"] == 0 and s.out_of_order == 1 for s in est.sensors)
    est, hist = make(tables, **{"estimator.delay_s": 0.03})         # 10 ms batches, batch 4 first: 0-9 ms too early
    forces = feed(est, hist, y, [4, 0, 1, 2, 3, *range(5, 100)], batch=10)
    assert all(s.counts["late"] == 10 for s in est.sensors) and est.start_ns == T0 + 10 * DT_NS
    omega, theta = hist.at(T0 + DT_NS * np.arange(10, len(y)))
    ref = KalmanEstimator(tables, "steady", omega[0], theta[0]).run(omega, theta, y[10:])
    got = np.array([forces[k] for k in range(10, len(y) - 40)])
    assert np.array_equal(got, ref.forces_n[:len(got)])


def test_samples_later_than_the_delay_are_counted_dropped_and_the_step_only_predicts(tables, run):
    y = run[:1000]
    est, hist = make(tables, **{"estimator.delay_s": 0.06})
    order = list(range(20))
    order[3], order[5] = order[5], order[3]          # batch 3 after batch 5: 100 ms late, beyond 60 ms
    forces = feed(est, hist, y, order)
    late = est.sensors[0].counts["late"]
    assert late > 0 and est.sensors[1].counts["late"] == late
    dropped = np.zeros(len(y), dtype=bool)
    dropped[150:150 + late] = True                   # the first samples of batch 3, filtered before it came
    y_ref = y.copy()
    y_ref[dropped] = np.nan
    ref = reference(tables, y_ref, hist)
    got = np.array([forces[k] for k in range(900)])
    assert np.array_equal(got, ref.forces_n[:900])


@pytest.mark.parametrize("bad, reason", [(np.nan, "non_finite"), (np.inf, "non_finite"),
                                         (2 * QUANTITY_LIMITS["acceleration"], "absurd")])
def test_bad_values_are_rejected_and_counted_and_never_reach_the_filter(tables, run, bad, reason):
    y = run[:400]
    est, hist = make(tables)
    y_bad = y.copy()
    y_bad[120:125, 0] = bad
    forces = feed(est, hist, y_bad, range(8))
    assert est.sensors[0].counts[reason] == 5 and est.sensors[0].used == 395
    y_ref = y.copy()
    y_ref[120:125] = np.nan                          # without kgate's per-element use: the row only predicts
    y_ref[120:125, 1] = y[120:125, 1]
    got = np.array([forces[k] for k in range(300)])
    assert np.all(np.isfinite(got))
    assert np.array_equal(got, reference(tables, y_ref, hist).forces_n[:300])


def test_wrong_sizes_unknown_sensors_off_grid_duplicate_and_future_stamps_are_counted(tables, run):
    est, hist = make(tables)
    step_to(est, hist, T0)
    assert est.offer("ax", T0, [0, DT_NS], [1.0], T0) == 0 and est.sensors[0].counts["size"] == 1
    assert est.offer("ax", T0, [], [], T0) == 0 and est.sensors[0].counts["size"] == 2
    assert est.offer("nobody", T0, [0], [1.0], T0) == 0 and est.unknown == {"nobody": 1}
    assert est.offer("ax", T0, [0, DT_NS, DT_NS], [1.0, 2.0, 3.0], T0) == 2      # locks the grid at T0
    assert est.sensors[0].counts["duplicate"] == 1
    assert est.offer("ay", T0 + DT_NS // 3, [0], [1.0], T0) == 0 and est.sensors[1].counts["off_grid"] == 1
    assert est.offer("ay", T0 + DT_NS // 200, [0], [1.0], T0) == 1                # within 1 % of a period
    far = T0 + est.future_ns + DT_NS
    assert est.offer("ay", far, [0], [1.0], T0) == 0 and est.sensors[1].counts["future"] == 1


def test_a_silent_sensor_goes_stale_and_the_filter_carries_on_with_the_other(tables, run):
    y = run[:1000].copy()
    est, hist = make(tables, **{"estimator.sensor_timeout_s": 0.2})
    y_silent = y.copy()
    y_silent[400:, 1] = np.nan                       # ay stops after 0.4 s
    t_end = T0 + 1000 * DT_NS
    forces = {}
    for b in range(20):
        a = b * 50
        t = T0 + (a + 49) * DT_NS
        est.offer("ax", T0 + a * DT_NS, DT_NS * np.arange(50), y[a:a + 50, 0], t)
        if a < 400:
            est.offer("ay", T0 + a * DT_NS, DT_NS * np.arange(50), y[a:a + 50, 1], t)
        st = step_to(est, hist, t)
        if st is not None:
            forces.update(((tk - T0) // DT_NS, f) for tk, f in zip(st.t_ns, st.forces_n))
    by_name = {name: (level, values) for name, level, _, values in est.statuses(t_end)}
    assert by_name["sensor ax"][0] == OK and by_name["sensor ay"][0] == STALE
    assert by_name["estimator"][0] == OK
    got = np.array([forces[k] for k in range(880)])
    assert np.all(np.isfinite(got))
    assert np.array_equal(got, reference(tables, y_silent[:900], hist).forces_n[:880])


def test_the_grid_follows_a_sensor_clock_offset_and_the_angle_is_carried_to_the_sample_instant(tables):
    est, hist = make(tables)
    step_to(est, hist, T0 + 100 * DT_NS)
    off = T0 + DT_NS // 4                            # the sensors' clock: a quarter step after the twin's
    assert est.offer("ax", off, [0], [0.0], T0 + 100 * DT_NS) == 1
    est.offer("ay", off, [0], [0.0], T0 + 100 * DT_NS)
    step_to(est, hist, T0 + 200 * DT_NS)
    w, th = hist.at([off])
    assert w[0] == OMEGA and th[0] == pytest.approx(hist.at([T0])[1][0] + OMEGA * DT_NS / 4 * 1e-9, abs=1e-15)
    assert est.last.t_ns == off + (est.next_k - 1) * DT_NS


def test_fault_detection_learns_its_baseline_and_reports_model_fit(tables, run):
    est, hist = make(tables)
    feed(est, hist, run, range(40))
    rows = {name: (level, msg) for name, level, msg, _ in est.statuses(T0 + 2000 * DT_NS)}
    assert rows["model fit"][0] == OK and "CUSUM" in rows["model fit"][1]
    assert "excitation pull" in rows and "vibration ax" in rows
    assert est.residual.baseline is not None
