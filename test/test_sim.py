"""Transient engine (issue 3): exact discretisation, the solve_ivp reference, and the paper's findings."""
import numpy as np
import pytest

from rotor_twin.analysis import harmonic_response
from rotor_twin.config import ExcitationSpec
from rotor_twin.driveline import load_wind_scenario, simulate_driveline
from rotor_twin.reduction import ReducedModel, build_reduced
from rotor_twin.sim.discrete import discretize
from rotor_twin.sim.reference import reference_transient
from rotor_twin.sim.shaft import run_shaft
from rotor_twin.sim.transient import simulate

RPM = np.pi / 30


def sdof(omega0, zeta, amplitude):
    """x'' + 2 zeta w0 x' + w0^2 x = F_x, output y = x (a one-coordinate ReducedModel)."""
    e = ExcitationSpec(z_m=0.0, pole_multiple=1, amplitude_n=amplitude, law="constant", reference_speed_rpm=1.0)
    one = np.ones((1, 1, 1))
    return ReducedModel.build(method="lumped", excitation=(e,), bearings=[("b", 0.0)], dof_labels=["x"],
                              speeds_rad_s=np.array([0.0]), M=np.eye(1), C=2 * zeta * omega0 * one, K=omega0**2 * one,
                              G=0 * one, F=np.array([[[1.0, 0.0]]]), Yq=np.array([[[1.0], [0.0]]]),
                              Yv=np.zeros((1, 2, 1)))


def sdof_closed_form(t, omega0, zeta, a, w, phi0):
    """Response from rest to a cos(w t + phi0): steady state plus the decaying free vibration."""
    amp = a / np.hypot(omega0**2 - w**2, 2 * zeta * omega0 * w)
    lag = np.arctan2(2 * zeta * omega0 * w, omega0**2 - w**2)
    xp = amp * np.cos(w * t + phi0 - lag)
    xp0, vp0 = amp * np.cos(phi0 - lag), -amp * w * np.sin(phi0 - lag)
    sigma, wd = zeta * omega0, omega0 * np.sqrt(1 - zeta**2)
    c1 = -xp0
    c2 = (-vp0 + sigma * c1) / wd
    return xp + np.exp(-sigma * t) * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t))


@pytest.mark.parametrize("w", [3.0, 40.0, 400.0])
def test_exact_discretisation_matches_a_closed_form(w):
    """Driven damped oscillator from rest (any vibration text): exact at every step, any step size.

    dt = 2 ms is far beyond the explicit stability limit of the 400 rad/s case (w dt = 0.8 per
    step of the forcing and w0 dt = 0.2): the discretisation is exact for a held speed."""
    omega0, zeta, a, dt = 100.0, 0.05, 3.0, 2e-3
    m = sdof(omega0, zeta, a)
    t = np.arange(2000) * dt
    disc = discretize(m, dt, w, w, grid_step_rad_s=1.0)
    run = run_shaft(disc, np.full(t.size, w), w * t + 0.3)
    exact = sdof_closed_form(t, omega0, zeta, a, w, 0.3)
    np.testing.assert_allclose(run.forces_n[:, 0], exact, atol=1e-9 * np.abs(exact).max())


@pytest.fixture(scope="module")
def driveline(spec):
    _, wind = load_wind_scenario("config/scenarios/paper_ramp.yaml")
    return wind, simulate_driveline(spec, wind, 1e-3, 100.0)


def window_check(spec, dl, method, dof, t0, t1):
    m = build_reduced(spec, method, dof)
    d = discretize(m, 1e-3, dl.omega_rad_s.max(), 0.0)
    k0, k1 = int(round(t0 / 1e-3)), int(round(t1 / 1e-3)) + 1
    pre = run_shaft(d, dl.omega_rad_s[:k0], dl.theta_rad[:k0])
    fast = run_shaft(d, dl.omega_rad_s[k0:k1], dl.theta_rad[k0:k1], x0=pre.final_state)
    ref = reference_transient(m, dl.t_s[k0:k1], dl.omega_rad_s[k0:k1], dl.theta_rad[k0:k1], method="Radau",
                              rtol=1e-6, x0=pre.final_state)
    return fast, ref


def test_simulate_10s_window_matches_solve_ivp(spec, driveline):
    """10 s around the speed peak, SDE 20 modes: peak bearing forces within 0.5 % of Radau (rtol 1e-6)."""
    _, dl = driveline
    fast, ref = window_check(spec, dl, "sde", 20, 28.0, 38.0)
    np.testing.assert_allclose(fast.peak_max_n, ref.peak_max_n, rtol=0.005)
    np.testing.assert_allclose(fast.forces_n, ref.forces_n, atol=0.005 * np.abs(ref.forces_n).max())


def test_lumped200_peak_matches_solve_ivp_at_the_force_peak(spec, driveline):
    """The reference model itself, over 0.3 s ending at the bearing-2 force peak (t = 33.9 s)."""
    _, dl = driveline
    fast, ref = window_check(spec, dl, "lumped", 200, 33.7, 34.0)
    np.testing.assert_allclose(fast.peak_max_n[2:4], ref.peak_max_n[2:4], rtol=0.005)


@pytest.fixture(scope="module")
def runs(spec, driveline):
    wind, _ = driveline
    cases = [("lumped", 40), ("lumped", 80), ("lumped", 200), ("static", 8), ("static", 20), ("static", 40),
             ("sde", 8), ("sde", 16), ("sde", 24), ("cb", 20)]
    return {c: simulate(spec, c[0], c[1], wind, decimate=10, decimate_states=0, elastic=False) for c in cases}


def errors(runs, case):
    return 100 * (runs[case].peak_max_n / runs[("lumped", 200)].peak_max_n - 1)


def test_transient_peak_is_the_steady_state_at_the_peak_speed(spec, runs):
    """The ramp is slow: the transient peak at bearing 2 is the harmonic amplitude at that speed (5 %)."""
    r = runs[("lumped", 200)]
    k = int(np.argmax(r.forces_n[:, 3]))
    h = harmonic_response(build_reduced(spec, "lumped", 200), [r.omega_rad_s[k]])
    np.testing.assert_allclose(r.peak_max_n[2:4], h.amplitude_n[0, 2:4], rtol=0.05)


def test_lumped_mass_converges_as_elements_are_added(runs):
    e40, e80 = np.abs(errors(runs, ("lumped", 40))), np.abs(errors(runs, ("lumped", 80)))
    assert np.all(e80[2:4] < e40[2:4]) and np.max(e80) < np.max(e40)
    assert np.all(e80[2:4] < 2.0)


def test_sde_converges_within_2_percent_by_24_modes(runs):
    assert np.all(np.abs(errors(runs, ("sde", 24))[2:4]) < 2.0)
    assert np.abs(errors(runs, ("sde", 8))[2:4]).max() > np.abs(errors(runs, ("sde", 24))[2:4]).max()


def test_craig_bampton_converges(runs):
    assert np.all(np.abs(errors(runs, ("cb", 20))) < 2.0)


def test_static_modes_do_not_converge_over_the_bearings(runs):
    """Modes frozen at 4.3 rpm miss the bearings' stiffening: some bearing force is off by > 5 % at
    every DOF (bearing 3 or 4).  At bearing 2 alone they come close, unlike the paper's: the bearing-2
    force is mostly the quasi-static share of the generator force, which barely changes when the four
    bearings are frozen at 4.3 rpm (docs/validation.md)."""
    for d in (8, 20, 40):
        assert np.abs(errors(runs, ("static", d))).max() > 5.0, d
    assert np.abs(errors(runs, ("sde", 24))).max() < np.abs(errors(runs, ("static", 40))).max()


def test_progress_chunks_give_the_same_run(spec, driveline):
    from rotor_twin.progress import Progress
    wind, _ = driveline
    a = simulate(spec, "sde", 12, wind, t_end_s=20.0, decimate=3, decimate_states=7)
    with Progress(100, "test", enabled=False) as bar:
        b = simulate(spec, "sde", 12, wind, t_end_s=20.0, decimate=3, decimate_states=7, progress=bar)
    np.testing.assert_array_equal(a.forces_n, b.forces_n)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.peak_max_n, b.peak_max_n)
    assert bar.done == 100
