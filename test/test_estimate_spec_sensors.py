"""The estimator's plant from the model file's sensors (``plant_from_spec``) against the test helper.

Source of the check: ``test/estimate_util.accelerometer_map`` builds accelerometer rows from each
model's own state space by a different route (the model's acceleration rows through its basis, or
for cm the velocity half of its state basis P).  For lumped mass and SDE both routes are the same
algebra, so they must agree to rounding; for cm the helper's route misses the input's projection
(reduction/sensors.py), so there the independent check is the lumped-mass truth's harmonic response.
"""
import numpy as np
import pytest
from estimate_util import accelerometer_map, bearing_accelerometers, harmonic_truth

from rotor_twin.estimate import plant_from_spec
from rotor_twin.reduction import cm_model, lumped_model, sde_model
from rotor_twin.units import RPM_TO_RAD_S

OMEGA = 8.6 * RPM_TO_RAD_S


@pytest.fixture(scope="module")
def models(rotor):
    sp = [8.5 * RPM_TO_RAD_S, 8.75 * RPM_TO_RAD_S]
    return {"lumped": lumped_model(rotor), "sde": sde_model(rotor, 20, [5.0 * RPM_TO_RAD_S, 10.0 * RPM_TO_RAD_S]),
            "cm": cm_model(rotor, 40, sp, speeds_rad_s=sp, force_tol=None, max_inserted=0)}


@pytest.mark.parametrize("method", ["lumped", "sde"])
def test_plant_from_spec_agrees_with_the_helper_map(spec, rotor, models, method):
    model = models[method]
    plant = plant_from_spec(model, spec, bearing_accelerometers(rotor))
    helper, labels = accelerometer_map(rotor)
    assert plant.sensor_labels == labels
    np.testing.assert_array_equal(plant.sensor_noise_std, [1e-4] * 4)
    for w in (OMEGA, 6.3 * RPM_TO_RAD_S):
        Cs, Ds = plant.sensor_maps(w)
        Ch, Dh = helper(model, w)
        scale = np.abs(Ch).max()
        np.testing.assert_allclose(Cs, Ch, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(Ds, Dh, rtol=0, atol=1e-12 * max(np.abs(Dh).max(), 1e-30))


def test_cm_plant_from_spec_is_closer_to_the_truth_than_the_helper(spec, rotor, models):
    """cm 40 at 8.6 rpm: the SensorMap rows give the lumped truth's accelerations within 0.1 %; the
    helper's velocity-basis rows are percents off (reduction/sensors.py measured 6 % at bearing 3)."""
    sens = bearing_accelerometers(rotor)
    truth = plant_from_spec(models["lumped"], spec, sens)
    y_true, _ = harmonic_truth(models["lumped"], truth.sensors, OMEGA, 1.0, 0.0)
    cm = plant_from_spec(models["cm"], spec, sens)
    y_spec, _ = harmonic_truth(models["cm"], cm.sensors, OMEGA, 1.0, 0.0)
    y_help, _ = harmonic_truth(models["cm"], accelerometer_map(rotor)[0], OMEGA, 1.0, 0.0)
    err_spec, err_help = np.abs(y_spec / y_true - 1), np.abs(y_help / y_true - 1)
    assert err_spec.max() < 1e-3, err_spec
    assert err_help.max() > 10 * err_spec.max(), (err_help, err_spec)


def test_plant_from_spec_takes_the_model_files_sensors_and_refuses_bad_ones(spec, rotor, models):
    from dataclasses import replace
    sens = bearing_accelerometers(rotor)
    with_section = replace(spec, sensors=sens)
    plant = plant_from_spec(models["sde"], with_section)
    assert plant.sensor_labels == tuple(s.name for s in sens)
    with pytest.raises(ValueError, match=r"^sensors: none given"):
        plant_from_spec(models["sde"], replace(spec, sensors=()))
    with pytest.raises(ValueError, match=r"^sensors: noise_std of bearing_2\.ax must be > 0"):
        plant_from_spec(models["sde"], spec, (replace(sens[0], noise_std=0.0),) + sens[1:])
    with pytest.raises(ValueError, match=r"^sensors: the sensor map was built for another model"):
        plant.sensors(models["cm"], OMEGA)
