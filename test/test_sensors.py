"""Sensors (issue 17, item 2): the model file's section, the output maps of every method, the
steady-state readings against kinematics, the lumped-mass model and the issue's numbers.

Sources of the checks: kinematics of a steady harmonic (velocity = i w displacement, acceleration
= -w^2 displacement: the map computes acceleration from the equation of motion, so this checks it
independently); the lumped-mass model (the reduced models' readings against it); the issue's quoted
harmonic solve of an independent model of the shaft (about 4 and 0.9 mm/s^2 at bearing 2, 1.2 at
bearing 3, 6 at the generator, below 0.3 at bearings 1 and 4, 0.1-0.25 um), within 10 %.
"""
import copy

import numpy as np
import pytest
from conftest import MODEL

from rotor_twin.analysis.harmonic import sensor_response
from rotor_twin.config import ConfigError, SensorSpec, parse_model, read_yaml
from rotor_twin.model import build_rotor
from rotor_twin.reduction import build_reduced, lumped_model
from rotor_twin.reduction.sensors import sensor_map, sensor_map_of
from rotor_twin.sim.discrete import discretize
from rotor_twin.sim.stepper import ShaftStepper

RPM = np.pi / 30


def sensors_at(points, quantities=("displacement", "velocity", "acceleration")):
    """Every quantity and axis at each (name, z)."""
    return tuple(SensorSpec(f"{n}_{q[0]}{a}", z, a, q, 1e-4, 2000.0) for n, z in points for q in quantities
                 for a in ("x", "y"))


POINTS = [("b1", 0.0), ("b2", 5.0), ("b3", 8.0), ("gen", 6.0), ("b4", 10.0), ("mid", 2.3)]


def with_sensors(entries):
    data, _ = read_yaml(MODEL)
    data = copy.deepcopy(data)
    data["sensors"] = entries
    return parse_model(data, source="test")


def test_the_section_parses_and_the_shipped_files_have_none(spec):
    assert spec.sensors == ()
    s = with_sensors([{"name": "b2_ax", "z_m": 5.0, "axis": "x", "quantity": "acceleration", "noise_std": 1e-4,
                       "sample_rate_hz": 2000}, {"z_m": 8, "axis": "y", "quantity": "velocity", "noise_std": 0,
                                                 "sample_rate_hz": 500.0}])
    assert s.sensors == (SensorSpec("b2_ax", 5.0, "x", "acceleration", 1e-4, 2000.0),
                         SensorSpec("sensor_2", 8.0, "y", "velocity", 0.0, 500.0))
    assert s.sensors[0].unit == "m/s^2" and s.sha256 == ""


GOOD = {"name": "a", "z_m": 5.0, "axis": "x", "quantity": "acceleration", "noise_std": 1e-4, "sample_rate_hz": 2000}


@pytest.mark.parametrize("change,message", [
    ({"axis": "z"}, "test: sensors[0].axis: 'z' is not one of x, y"),
    ({"quantity": "jerk"}, "test: sensors[0].quantity: 'jerk' is not one of displacement, velocity, acceleration"),
    ({"noise_std": -1.0}, "test: sensors[0].noise_std: -1 is outside the allowed range [0, 1000]"),
    ({"sample_rate_hz": 0}, "test: sensors[0].sample_rate_hz: 0 is outside the allowed range (0, 100000]"),
    ({"z_m": 12.0}, "test: sensors[0].z_m: 12 m lies outside the shaft; allowed range [0, 10] m"),
    ({"rate": 3}, "test: sensors[0]: unknown key(s) rate"),
    ({"noise_std": float("nan")}, "test: sensors[0].noise_std: must be finite"),
])
def test_bad_sensors_are_one_line_errors_naming_the_key(change, message):
    with pytest.raises(ConfigError) as err:
        with_sensors([GOOD | change])
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_two_sensors_of_one_name_are_refused():
    with pytest.raises(ConfigError, match=r"^test: sensors\[1\]\.name: 'a' names two sensors"):
        with_sensors([GOOD, GOOD])


@pytest.fixture(scope="module")
def models(spec):
    out = {"lumped": lumped_model(build_rotor(spec))}
    for method, dof in (("sde", 20), ("cm", 40), ("cb", 30), ("static", 20)):
        out[method] = build_reduced(spec, method, dof)
    return out


@pytest.mark.parametrize("method", ["lumped", "sde", "cm", "cb", "static"])
def test_readings_obey_the_kinematics_of_a_harmonic(spec, models, method):
    """At 8.6 rpm (order 200, 28.7 Hz): velocity = i w displacement and acceleration = -w^2
    displacement, per sensor, to 1e-9 of the largest reading (the acceleration map is the equation
    of motion, not a derivative; cm's maps are the derivatives of its displacement, so there this
    checks the inputs' rotation and the residual's part)."""
    smap = sensor_map_of(spec, models[method], sensors_at(POINTS))
    w = 8.6 * RPM
    h = sensor_response(smap, [w])
    p = h.orders[0]
    om = p * w
    ph = h.phasors[0, 0].reshape(len(POINTS), 3, 2)        # point, quantity, axis
    d, v, a = ph[:, 0], ph[:, 1], ph[:, 2]
    tol = 1e-9
    np.testing.assert_allclose(v, 1j * om * d, rtol=0, atol=tol * np.abs(v).max())
    np.testing.assert_allclose(a, -om**2 * d, rtol=0, atol=tol * np.abs(a).max())


@pytest.mark.parametrize("method,tol", [("cb", 1e-4), ("cm", 0.02), ("sde", 0.10), ("static", 0.5)])
def test_reduced_readings_against_the_lumped_mass_model(spec, models, method, tol):
    """Accelerometers (x, y) at bearings 2 and 3 and at the generator, 8.6 rpm: each reduced model's
    steady amplitude within ``tol`` of the lumped-mass model's on the channels above 1 mm/s^2.
    CB 30 keeps every interface DOF and is exact to 1e-4; cm 40 within 2 %; SDE 20 projects on
    undamped modes of a shaft with heavily damped bearings, a model error the issue quotes (3.7 %
    on forces), up to 7.6 % here at bearing 3: 10 %; the static modes, frozen at 4.3 rpm, are the
    paper's failing method: 50 %."""
    sensors = sensors_at([("b2", 5.0), ("b3", 8.0), ("gen", 6.0)], ("acceleration",))
    w = 8.6 * RPM
    ref = sensor_response(sensor_map_of(spec, models["lumped"], sensors), [w]).amplitude[0]
    got = sensor_response(sensor_map_of(spec, models[method], sensors), [w]).amplitude[0]
    big = ref > 1e-3
    assert big.sum() >= 4
    assert np.all(np.abs(got[big] - ref[big]) <= tol * ref[big])


def test_the_issues_accelerations_at_8_6_rpm(spec, models):
    """Lumped mass 200 DOF at 8.6 rpm, the 200x pull (28.7 Hz): the issue's numbers within 10 %."""
    sensors = sensors_at([(b.name, b.z_m) for b in spec.bearings] + [("gen", 6.0)], ("displacement", "acceleration"))
    h = sensor_response(sensor_map_of(spec, models["lumped"], sensors), [8.6 * RPM])
    amp = dict(zip(h.labels, h.amplitude[0]))
    assert h.orders == (200,)
    for name, want in (("bearing_2_ax", 4e-3), ("bearing_2_ay", 0.9e-3), ("bearing_3_ax", 1.2e-3), ("gen_ax", 6e-3)):
        assert amp[name] == pytest.approx(want, rel=0.10), name
    for b in ("bearing_1", "bearing_4"):
        assert amp[f"{b}_ax"] < 0.35e-3 and amp[f"{b}_ay"] < 0.35e-3
    for name in ("bearing_2_dx", "gen_dx"):
        assert 0.1e-6 <= amp[name] <= 0.25e-6, name


def test_time_domain_readings_settle_to_the_harmonic_ones(spec):
    """Lumped mass on 10 elements at a held 8.5 rpm (a grid speed): the maps applied to the kernel's
    states and inputs at every step settle to the harmonic readings (1e-7 after 12 s)."""
    rotor = build_rotor(spec, 10)
    model = lumped_model(rotor)
    smap = sensor_map(model, rotor, sensors_at([("b2", 5.0), ("gen", 6.0)]))
    w, dt, k = 8.5 * RPM, 1e-3, 16000
    disc = discretize(model, dt, w, w)
    st = ShaftStepper(disc, k)
    q = np.zeros((k, disc.n_state))
    ph = (st.phase_rad[0] + 200 * w * dt * np.arange(k)) % (2 * np.pi)
    amp = model.excitation_amplitude(np.full(k, w))
    st.integrate(np.full(k, w), np.ascontiguousarray(ph[:, None]), q_out=q, amplitude_n=amp)
    Cs, Ds = smap.at(w)
    u = np.column_stack([amp[:, 0] * np.cos(ph), amp[:, 0] * np.sin(ph)])
    y = q @ Cs.T + u @ Ds.T
    h = sensor_response(smap, [w])
    t = np.arange(k) * dt
    ref = (h.phasors[0, 0][None, :] * np.exp(1j * 200 * w * t)[:, None]).real
    late = t >= 12.0
    scale = np.abs(ref[late]).max(axis=0)
    assert np.all(np.abs(y[late] - ref[late]).max(axis=0) <= 1e-7 * scale)
