"""Excitation identification on the 10 MW shaft: an SDE twin against a lumped-mass truth.

Source: the truth is the lumped-mass 200-DOF model's exact harmonic steady state at 8.6 rpm (its
own state space solved at the 200x frequency), a different model from the twins: SDE 20 with
reference speeds 5 and 10 rpm (8.6 rpm interpolated as the twin's tables are) and cm 40 with table
speeds 8.5 and 8.75 rpm (built in seconds; the default cm 40 refines its tables to 0.5 % in force); the
accelerometer maps are the model file's sensors' (``plant_from_spec``, reduction/sensors.py) for
the truth and both twins.  Target from
issue 17: after 60 s at 8.6 rpm, amplitude
(truth x 1.3) within 2 % and phase (truth + 45 deg) within 2 deg, with 1e-4 m/s^2 RMS noise on x and
y at bearings 2 and 3.
"""
import numpy as np
import pytest
from estimate_util import bearing_accelerometers, harmonic_truth

from rotor_twin.estimate import (
    KalmanEstimator,
    amplitude_std_after,
    build_tables,
    plant_from_spec,
    speed_grid,
)
from rotor_twin.reduction import cm_model, lumped_model, sde_model
from rotor_twin.units import RPM_TO_RAD_S

DT = 5e-4
OMEGA = 8.6 * RPM_TO_RAD_S
NOISE_STD = 1e-4


@pytest.fixture(scope="module")
def twin(spec, rotor):
    sde = sde_model(rotor, 20, [5.0 * RPM_TO_RAD_S, 10.0 * RPM_TO_RAD_S])
    return plant_from_spec(sde, spec, bearing_accelerometers(rotor, noise_std=NOISE_STD))


@pytest.fixture(scope="module")
def truth(spec, rotor):
    return plant_from_spec(lumped_model(rotor), spec, bearing_accelerometers(rotor, noise_std=NOISE_STD))


@pytest.fixture(scope="module")
def twin_cm(spec, rotor):
    speeds = [8.5 * RPM_TO_RAD_S, 8.75 * RPM_TO_RAD_S]
    cm = cm_model(rotor, 40, speeds, speeds_rad_s=speeds, force_tol=None, max_inserted=0)
    return plant_from_spec(cm, spec, bearing_accelerometers(rotor, noise_std=NOISE_STD))


def _identify(rotor, plant, truth):
    y_ph, f_ph = harmonic_truth(truth.model, truth.sensors, OMEGA, 1.3, np.pi / 4)
    n = int(round(60.0 / DT))
    theta = OMEGA * DT * np.arange(n)
    phi = 200 * theta + rotor.spec.excitation[0].phase_rad
    rng = np.random.default_rng(2026)
    Y = np.real(y_ph[None, :] * np.exp(1j * phi)[:, None]) + NOISE_STD * rng.standard_normal((n, len(y_ph)))
    tb = build_tables(plant, DT, speed_grid(OMEGA - 0.01, OMEGA + 0.01, 0.25 * RPM_TO_RAD_S))
    assert tb.identified.all()
    out = KalmanEstimator(tb, "steady", OMEGA, theta[0]).run(np.full(n, OMEGA), theta, Y)
    last = slice(n - int(10.0 / DT), n)
    f_true = np.real(f_ph[None, :] * np.exp(1j * phi)[:, None])[last]
    err = np.sqrt(np.mean((out.forces_n[last] - f_true) ** 2, axis=0)) / np.sqrt(np.mean(f_true ** 2, axis=0))
    return out, err


def test_sensor_maps_see_the_truths_accelerations(twin, truth):
    """The twin's acceleration phasors at bearings 2 and 3 (x) against the lumped truth's: within the
    reduction's error; the x channels carry mm/s^2 (issue 17: about 4 and 1.2 mm/s^2), far above 1e-4."""
    y_truth, _ = harmonic_truth(truth.model, truth.sensors, OMEGA, 1.0, 0.0)
    y_twin, _ = harmonic_truth(twin.model, twin.sensors, OMEGA, 1.0, 0.0)
    big = [0, 2]                       # b2.ax, b3.ax
    np.testing.assert_allclose(np.abs(y_twin[big]), np.abs(y_truth[big]), rtol=0.05)
    assert np.all(np.abs(y_truth[big]) > 1e-3)


def test_amplitude_is_observable_at_running_speeds_and_not_at_rest(twin):
    std = [amplitude_std_after(twin, r * RPM_TO_RAD_S, DT, 1.0)[0] for r in (0.0, 1.0, 5.0, 8.6, 10.0)]
    assert std[0] > 1e3 or np.isinf(std[0])
    assert max(std[2:]) < 0.01, std         # 1 % of the amplitude from 1 s of data at 5-10 rpm
    assert std[1] > std[2]                  # weaker at low speed (speed-squared force, low frequency)


@pytest.mark.parametrize("which", ["sde", "cm"])
def test_identifies_amplitude_and_phase_of_a_changed_excitation_in_60_s(rotor, twin, twin_cm, truth, which):
    out, err = _identify(rotor, twin if which == "sde" else twin_cm, truth)
    alpha = out.amplitude_factor[-1, 0]
    dphase_deg = np.degrees(out.phase_rad[-1, 0] - rotor.spec.excitation[0].phase_rad)
    assert abs(alpha / 1.3 - 1) < 0.02, alpha
    assert abs(dphase_deg - 45.0) < 2.0, dphase_deg
    # the open loop (nominal excitation) is 30 % and 45 deg off: the test can tell
    assert abs(out.amplitude_factor[0, 0] - 1.0) < 0.2
    # the forces follow: the heavily loaded bearings 2 and 3 (x and y) within 10 % NRMSE over the last 10 s
    assert np.all(err[2:6] < 0.1), err
    if which == "cm":
        # cm 40 carries the truth's dynamics at this speed to well under 1 %: every bearing within 3 %
        # and the innovations consistent with S (mean NIS = the 4 sensors, Bar-Shalom et al. 2001)
        assert np.all(err < 0.03), err
        assert abs(np.nanmean(out.nis[int(10.0 / DT):]) / 4 - 1) < 0.05
