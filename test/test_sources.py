"""Several excitation sources (issue 17, item 1): the model file's list, every method, the kernel,
the harmonic solve.

Independent evidence: the system is linear, so a run with two sources is the sum of the runs with
each alone (to rounding); a one-coordinate model under two orders against its closed form; an
order-1 source on the default shaft against the frequency-domain steady state (a different
algorithm: one complex solve instead of 20 000 exact steps); the kernel's three-source run against
scipy's Radau (rtol 1e-6).  The shipped single-source files are checked bitwise elsewhere (the
kernel, stepper and CLI tests run them unchanged).
"""
import copy

import numpy as np
import pytest
from conftest import MODEL
from helpers import small_model

from rotor_twin.analysis import harmonic_response
from rotor_twin.config import ConfigError, ExcitationSpec, parse_model, read_yaml
from rotor_twin.reduction import ReducedModel
from rotor_twin.sim.discrete import discretize
from rotor_twin.sim.kernel import shaft_steps
from rotor_twin.sim.reference import reference_transient
from rotor_twin.sim.shaft import run_shaft
from rotor_twin.sim.stepper import ShaftStepper, excitation_phases

RPM = np.pi / 30

PULL = {"name": "magnetic_pull", "z_m": 6.0, "pole_multiple": 200, "amplitude_n": 20000.0, "law": "speed_squared",
        "reference_speed_rpm": 8.6, "phase_rad": 0.0}
UNBALANCE = {"name": "hub_unbalance", "z_m": 0.0, "pole_multiple": 1, "amplitude_n": 50000.0,
             "law": "speed_squared", "reference_speed_rpm": 8.6, "phase_rad": 0.3}
BLADES = {"name": "blade_passing", "z_m": 0.0, "pole_multiple": 3, "amplitude_n": 30000.0, "law": "constant",
          "phase_rad": -1.1}


def spec_with(*sources):
    data, _ = read_yaml(MODEL)
    data = copy.deepcopy(data)
    data["excitation"] = [dict(s) for s in sources]
    return parse_model(data, source="test")


# --- the model file -------------------------------------------------------------------------------

def test_the_old_mapping_is_one_source_and_the_list_keeps_its_order(spec):
    assert len(spec.excitation) == 1 and spec.excitation[0].name == "excitation"
    assert spec.excitation[0].pole_multiple == 200 and spec.excitation[0].amplitude_n == 20000.0
    two = spec_with(PULL, UNBALANCE, BLADES)
    assert [e.name for e in two.excitation] == ["magnetic_pull", "hub_unbalance", "blade_passing"]
    assert [e.pole_multiple for e in two.excitation] == [200, 1, 3]
    one = spec_with({k: v for k, v in PULL.items() if k != "name"})
    assert one.excitation[0].name == "source_1"
    # the list form of the shipped source gives the shipped model
    same = spec_with({k: v for k, v in PULL.items() if k != "name"} | {"name": "excitation"})
    assert same.excitation == spec.excitation


@pytest.mark.parametrize("sources,message", [
    ([], "test: excitation: 0 sources given; allowed 1 to 64"),
    ([PULL, PULL], "test: excitation[1].name: 'magnetic_pull' names two sources"),
    ([PULL | {"pole_multiple": 0}], "test: excitation[0].pole_multiple"),
    ([PULL, UNBALANCE | {"z_m": 11.0}], "test: excitation[1].z_m: 11 m lies outside the shaft"),
    ([PULL | {"law": "cubic"}], "test: excitation[0].law: 'cubic' is not one of constant, speed_squared"),
    ([PULL | {"order": 3}], "test: excitation[0]"),
])
def test_bad_sources_are_one_line_errors_naming_the_key(sources, message):
    with pytest.raises(ConfigError) as err:
        spec_with(*sources)
    text = str(err.value)
    assert text.startswith(message) and "\n" not in text


# --- every method carries every source --------------------------------------------------------------

METHODS = [("lumped", 40), ("static", 8), ("sde", 8), ("cb", 8), ("cm", 24)]


@pytest.fixture(scope="module")
def three():
    return spec_with(PULL, UNBALANCE, BLADES)


@pytest.fixture(scope="module")
def trajectory():
    """3 s of the paper's ramp around 8 rpm: a steady climb, sampled at 1 ms."""
    t = np.arange(3001) * 1e-3
    om = (7.5 + 0.4 * t) * RPM
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (om[1:] + om[:-1]) * 1e-3)])
    return t, om, theta


def kernel_run(disc, om, ph, amp):
    k, m, n2 = om.size, disc.m, disc.n_state
    x = np.zeros(n2)
    y, q = np.zeros((k, m)), np.zeros((k, n2))
    mx, mn, ab = np.full(m, -np.inf), np.full(m, np.inf), np.zeros(m)
    shaft_steps(disc.W, disc.grid_start_rad_s, disc.grid_step_rad_s, x, om, np.ascontiguousarray(ph),
                np.ascontiguousarray(amp), y, q, 1, 1, mx, mn, ab, 128, disc.band)
    return y, q


@pytest.mark.parametrize("method,dof", METHODS)
def test_three_sources_are_the_sum_of_each_alone(three, trajectory, method, dof):
    """Superposition in the kernel, every method: all three sources at once = the sum of the three
    runs with the other amplitudes zero, states and forces, to 1e-12 of each channel's maximum."""
    _, om, theta = trajectory
    model = small_model(three, method, dof)
    assert model.n_sources == 3
    disc = discretize(model, 1e-3, om.max(), om.min())
    assert disc.n_inputs == 6 and disc.Wc.shape[1] == disc.n_state + 6
    ph, amp = excitation_phases(model.excitation, theta), model.excitation_amplitude(om)
    y_all, q_all = kernel_run(disc, om, ph, amp)
    y_sum, q_sum = np.zeros_like(y_all), np.zeros_like(q_all)
    for s in range(3):
        a = np.zeros_like(amp)
        a[:, s] = amp[:, s]
        y, q = kernel_run(disc, om, ph, a)
        assert np.abs(y).max() > 1e-3 * np.abs(y_all).max()          # each source matters
        y_sum += y
        q_sum += q
    scale = np.abs(y_all).max(axis=0)
    assert np.all(np.abs(y_all - y_sum).max(axis=0) <= 1e-12 * scale)
    np.testing.assert_allclose(q_all, q_sum, rtol=0, atol=1e-12 * np.abs(q_all).max())


@pytest.mark.parametrize("method,dof", METHODS[:4])     # cm refines its table speeds for every source
def test_adding_a_source_leaves_the_first_ones_response(spec, three, trajectory, method, dof):
    """The magnetic pull alone in the three-source model gives the one-source model's forces (1e-9):
    the added rotation blocks of the discretisation do not perturb the first source's columns."""
    _, om, theta = trajectory
    m1, m3 = small_model(spec, method, dof), small_model(three, method, dof)
    d1, d3 = discretize(m1, 1e-3, om.max(), om.min()), discretize(m3, 1e-3, om.max(), om.min())
    ph1, amp1 = excitation_phases(m1.excitation, theta), m1.excitation_amplitude(om)
    y1, _ = kernel_run(d1, om, ph1, amp1)
    amp3 = m3.excitation_amplitude(om)
    amp3[:, 1:] = 0.0
    y3, _ = kernel_run(d3, om, excitation_phases(m3.excitation, theta), amp3)
    np.testing.assert_allclose(y3, y1, rtol=0, atol=1e-9 * np.abs(y1).max())


# --- independent references -------------------------------------------------------------------------

def sdof_two_orders(omega0, zeta):
    """x'' + 2 zeta w0 x' + w0^2 x = F_x of two sources (orders 1 and 3) on one coordinate."""
    e1 = ExcitationSpec(z_m=0.0, pole_multiple=1, amplitude_n=2.0, law="constant", reference_speed_rpm=1.0,
                        phase_rad=0.4, name="a")
    e3 = ExcitationSpec(z_m=0.0, pole_multiple=3, amplitude_n=0.7, law="constant", reference_speed_rpm=1.0,
                        phase_rad=-1.0, name="b")
    one = np.ones((1, 1, 1))
    return ReducedModel.build(method="lumped", excitation=(e1, e3), bearings=[("b", 0.0)], dof_labels=["x"],
                              speeds_rad_s=np.array([0.0]), M=np.eye(1), C=2 * zeta * omega0 * one,
                              K=omega0**2 * one, G=0 * one, F=np.array([[[1.0, 0.0, 1.0, 0.0]]]),
                              Yq=np.array([[[1.0], [0.0]]]), Yv=np.zeros((1, 2, 1)))


def sdof_closed_form(t, omega0, zeta, a, w, phi0):
    """Response from rest to a cos(w t + phi0): steady state plus the decaying free vibration."""
    amp = a / np.hypot(omega0**2 - w**2, 2 * zeta * omega0 * w)
    lag = np.arctan2(2 * zeta * omega0 * w, omega0**2 - w**2)
    xp0, vp0 = amp * np.cos(phi0 - lag), -amp * w * np.sin(phi0 - lag)
    sigma, wd = zeta * omega0, omega0 * np.sqrt(1 - zeta**2)
    c1 = -xp0
    c2 = (-vp0 + sigma * c1) / wd
    return amp * np.cos(w * t + phi0 - lag) + np.exp(-sigma * t) * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t))


def test_two_orders_on_one_coordinate_match_the_closed_form():
    """From rest at a held speed, orders 1 and 3 at once: x(t) = the two closed-form responses added
    (1e-9 of the peak: the discretisation is exact for a held speed)."""
    w0, zeta, omega = 2 * np.pi * 1.3, 0.05, 2.0
    model = sdof_two_orders(w0, zeta)
    disc = discretize(model, 1e-3, omega, omega, grid_step_rad_s=omega)
    st = ShaftStepper(disc, 8000)
    y = np.zeros((8000, disc.m))
    st.advance_held(omega, 8000, y)
    t = np.arange(8000) * 1e-3
    ref = sdof_closed_form(t, w0, zeta, 2.0, omega, 0.4) + sdof_closed_form(t, w0, zeta, 0.7, 3 * omega, -1.0)
    np.testing.assert_allclose(y[:, 0], ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    h = harmonic_response(model, [omega])
    assert h.orders == (1, 3)
    amp1 = 2.0 / np.hypot(w0**2 - omega**2, 2 * zeta * w0 * omega)
    amp3 = 0.7 / np.hypot(w0**2 - 9 * omega**2, 2 * zeta * w0 * 3 * omega)
    np.testing.assert_allclose(np.abs(h.phasors_n[0, :, 0]), [amp1, amp3], rtol=1e-12)
    assert h.amplitude_n[0, 0] == pytest.approx(amp1 + amp3, rel=1e-12)


def test_order_one_unbalance_settles_to_the_harmonic_steady_state(three):
    """The default shaft (lumped, 10 elements) at a held 8.5 rpm (a grid speed, exact blend) with all
    three sources: after 12 s (the transient decays as exp(-alpha t / 2) = e^-60) the kernel's
    forces are Re(sum over orders of the harmonic solve's phasors e^{i p Omega t}) to 1e-7."""
    model = small_model(three, "lumped", 40)
    w = 8.5 * RPM
    dt, k = 1e-3, 20000
    disc = discretize(model, dt, w, w)
    st = ShaftStepper(disc, k)
    y = np.zeros((k, disc.m))
    st.advance_held(w, k, y)
    h = harmonic_response(model, [w])
    t = np.arange(k) * dt
    ref = sum((h.phasors_n[0, j][None, :] * np.exp(1j * p * w * t)[:, None]).real for j, p in enumerate(h.orders))
    late = t >= 12.0
    scale = np.abs(ref[late]).max(axis=0)
    assert np.all(np.abs(y[late] - ref[late]).max(axis=0) <= 1e-7 * scale)
    # the order-1 part alone is what the unbalance makes: its phasor carries the source's phase
    one = small_model(spec_with(UNBALANCE), "lumped", 40)
    h1 = harmonic_response(one, [w])
    np.testing.assert_allclose(h.phasors_n[0, 1], h1.phasors_n[0, 0], rtol=1e-12,
                               atol=1e-12 * np.abs(h1.phasors_n).max())


def test_three_sources_along_a_ramp_match_solve_ivp(three, trajectory):
    """SDE 8 on the 10-element mesh, 3 s of a speed climb, three orders: the kernel's forces within
    0.5 % of the largest force of Radau at rtol 1e-6 (as test_sim checks the one-source model)."""
    t, om, theta = trajectory
    model = small_model(three, "sde", 8)
    disc = discretize(model, 1e-3, om.max(), om.min())
    fast = run_shaft(disc, om, theta)
    ref = reference_transient(model, t, om, theta, method="Radau", rtol=1e-6)
    np.testing.assert_allclose(fast.forces_n, ref.forces_n, rtol=0, atol=0.005 * np.abs(ref.forces_n).max())


def test_stepper_with_three_sources_carries_every_phase_over_any_split(three):
    disc = discretize(small_model(three, "sde", 8), 1e-3, 10 * RPM)
    om = np.linspace(2, 9, 301) * RPM
    theta = np.concatenate([[0.0], np.cumsum(om * 1e-3)])
    one, two = ShaftStepper(disc, 300), ShaftStepper(disc, 300)
    y1, y2 = np.zeros((300, disc.m)), np.zeros((300, disc.m))
    one.advance(om[:300], theta[:300], theta[300], y1)
    two.advance(om[:120], theta[:120], theta[120], y2[:120])
    two.advance(om[120:300], theta[120:300], theta[300], y2[120:])
    np.testing.assert_allclose(y2, y1, rtol=0, atol=1e-9 * np.abs(y1).max())
    np.testing.assert_allclose(two.phase_rad, one.phase_rad, atol=1e-9)
    want = excitation_phases(three.excitation, theta[300:])[0]
    np.testing.assert_allclose(one.phase_rad, want, atol=1e-9)
    assert one.outputs(om[-1]).shape == (disc.m,)


def test_the_twin_builds_and_steps_a_three_source_model(three):
    """build_twin (what twin_node runs at start-up) on a three-source model: the core's state after
    0.2 s at a held speed is the offline run's, and the forecast table sums the orders."""
    from rotor_twin.twin.build import build_twin
    from rotor_twin.twin.settings import validate
    settings = validate({"method": "sde", "dof": 8, "cache_dir": "off", "mode": "follow"})
    twin = build_twin(three, settings)
    core, w = twin.core, 6 * RPM
    out = core.advance(200_000_000, omega_rad_s=w)
    n = int(round(0.2 / core.dt_s))
    theta = w * core.dt_s * np.arange(n)
    run = run_shaft(core.disc, np.full(n, w), theta)
    np.testing.assert_allclose(np.concatenate([out.q, out.qdot]), run.final_state, rtol=1e-9,
                               atol=1e-12 * np.abs(run.final_state).max())
    assert core.shaft.phase_rad.shape == (3,)
    h = harmonic_response(twin.model, twin.forecast_speeds_rad_s[40:41])
    np.testing.assert_allclose(twin.forecast_amplitude_n[40], np.abs(h.phasors_n[0]).sum(axis=0), rtol=1e-12)
