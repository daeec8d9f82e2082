"""Fault detection on the real estimator: excitation x 1.2 and bearing 3 stiffness x 0.8 detected within 30 s.

Source: the truth is the lumped-mass 200-DOF model's exact harmonic steady state at 8.6 rpm
(test/estimate_util.py), its excitation x 1.3 and +45 deg as in test_estimate_turbine.py, stepped
x 1.2 at t = 60 s (the steady state switched at once: the shaft's own transient is left out); the
twin is SDE 20 with 1e-4 m/s^2 RMS noise on x and y at bearings 2 and 3.  The stiffness fault is
the same truth with bearing 3's stiffness table x 0.8 (``sim.measure.faulty_spec``) from t = 60 s.
Target from issue 17: each detected within 30 s, no alarm before the step.
"""
import numpy as np
import pytest
from estimate_util import accelerometer_map, harmonic_truth

from rotor_twin.config.faults import FaultSpec
from rotor_twin.estimate import (
    KalmanEstimator,
    ReducedPlant,
    ResidualSettings,
    ResidualTest,
    TrackedSettings,
    TrackedTest,
    amplitude_correlation_s,
    build_tables,
    speed_grid,
)
from rotor_twin.model import build_rotor
from rotor_twin.reduction import lumped_model, sde_model
from rotor_twin.sim.measure import faulty_spec
from rotor_twin.units import RPM_TO_RAD_S

DT = 5e-4
OMEGA = 8.6 * RPM_TO_RAD_S
NOISE_STD = 1e-4
T_STEP, T_END, T_SKIP = 60.0, 100.0, 5.0


def _run(rotor, spec, fault):
    sensors, labels = accelerometer_map(rotor)
    plant = ReducedPlant(sde_model(rotor, 20, [5.0 * RPM_TO_RAD_S, 10.0 * RPM_TO_RAD_S]), sensors, labels,
                         [NOISE_STD] * len(labels))
    truth = lumped_model(rotor)
    y1, _ = harmonic_truth(truth, sensors, OMEGA, 1.3, np.pi / 4)
    if fault == "amplitude":
        y2, _ = harmonic_truth(truth, sensors, OMEGA, 1.3 * 1.2, np.pi / 4)
    else:
        bad = build_rotor(faulty_spec(spec, [FaultSpec("bearing_stiffness", "bearing_3", T_STEP, factor=0.8)]))
        y2, _ = harmonic_truth(lumped_model(bad), sensors, OMEGA, 1.3, np.pi / 4)
    n = int(round(T_END / DT))
    t = DT * np.arange(n)
    theta = OMEGA * t
    phi = 200 * theta + rotor.spec.excitation[0].phase_rad
    ph = np.where((t >= T_STEP)[:, None], y2[None, :], y1[None, :])
    rng = np.random.default_rng(1717)
    Y = np.real(ph * np.exp(1j * phi)[:, None]) + NOISE_STD * rng.standard_normal((n, len(y1)))
    tb = build_tables(plant, DT, speed_grid(OMEGA - 0.01, OMEGA + 0.01, 0.25 * RPM_TO_RAD_S))
    out = KalmanEstimator(tb, "steady", OMEGA, theta[0], settle_steps=int(2.0 / DT)).run(np.full(n, OMEGA), theta, Y)
    return tb, out, np.round(t * 1e9).astype(np.int64)


@pytest.fixture(scope="module")
def run(rotor, spec):
    return _run(rotor, spec, "amplitude")


def test_an_excitation_growth_of_20_percent_is_detected_within_30_s(run):
    tb, out, t_ns = run
    keep = t_ns >= T_SKIP * 1e9                      # after the filter has locked on
    alpha = out.amplitude_factor[keep, 0]
    std = (out.amplitude_std_n / out.amplitude_n * out.amplitude_factor)[keep, 0]
    tau = amplitude_correlation_s(np.median(std), tb.noise.amplitude_walk_per_sqrt_s)
    test = TrackedTest(TrackedSettings(decorrelation_s=max(3 * tau, 0.5), settle_s=30.0), name="pole_passing")
    _, _, alarms = test.run(t_ns[keep], alpha, std)
    assert test.baseline == pytest.approx(1.3, rel=0.02)
    assert alarms, test.status().message
    a = alarms[0]
    delay = a.t_ns * 1e-9 - T_STEP
    print(f"amplitude x1.2 on SDE 20: tau {tau:.3f} s, std {np.median(std):.2e}, alarm after {delay:.2f} s, "
          f"onset {a.onset_ns * 1e-9:.2f} s")
    assert 0.0 < delay < 30.0, a                     # and so no alarm before the step
    assert T_STEP - 3 * tau - 1.0 <= a.onset_ns * 1e-9 <= a.t_ns * 1e-9


def test_the_nis_of_the_healthy_part_with_its_learned_baseline_raises_no_residual_alarm(run):
    """The SDE twin's model error biases its NIS; learned over 20 s, the healthy 35 s before the step stay quiet."""
    _, out, t_ns = run
    keep = (t_ns >= T_SKIP * 1e9) & (t_ns < T_STEP * 1e9)
    test = ResidualTest(ResidualSettings(out.innovations.shape[1], 1.0 / DT, settle_s=20.0))
    r = test.run(t_ns[keep], out.nis[keep])
    print(f"SDE 20 NIS baseline {test.baseline:.3f} (m = {out.innovations.shape[1]}), max CUSUM {r.cusum.max():.2f} "
          f"of {test.thresholds.cusum_error:.2f}")
    assert r.alarms == []


def test_bearing_3_stiffness_down_20_percent_is_detected_in_the_nis_within_30_s(rotor, spec):
    _, out, t_ns = _run(rotor, spec, "stiffness")
    keep = t_ns >= T_SKIP * 1e9
    test = ResidualTest(ResidualSettings(out.innovations.shape[1], 1.0 / DT, settle_s=20.0))
    r = test.run(t_ns[keep], out.nis[keep])
    assert r.alarms, test.status().message
    a = r.alarms[0]
    delay = a.t_ns * 1e-9 - T_STEP
    before = np.nanmean(out.nis[keep & (t_ns < T_STEP * 1e9)])
    after = np.nanmean(out.nis[t_ns >= T_STEP * 1e9])
    print(f"bearing_3 stiffness x0.8 on SDE 20: NIS mean {before:.3f} -> {after:.3f}, {a.kind} alarm after "
          f"{delay:.2f} s, onset {a.onset_ns * 1e-9:.2f} s")
    assert 0.0 < delay < 30.0, a
    assert a.onset_ns <= round(T_STEP * 1e9) <= a.t_ns
