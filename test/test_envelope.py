"""The shaft as complex envelopes (rotor_twin.sim.envelope) against the 0.5 ms kernel and the harmonic solve."""
import numpy as np
import pytest

from rotor_twin.analysis.harmonic import harmonic_response
from rotor_twin.driveline import load_wind_scenario
from rotor_twin.sim.envelope import build_envelope_tables, envelope_steps
from rotor_twin.twin.core import TwinCore

RPM = np.pi / 30.0
H = 0.05


@pytest.fixture(scope="module")
def tables(sde24):
    return build_envelope_tables(sde24, 25.7 * RPM)


def _run(tab, c, g, omega, dtheta):
    env = np.empty((omega.size, tab.m))
    envelope_steps(c, g, tab.lam, tab.decay(H), tab.V, tab.Vinv, tab.b, tab.CV, tab.d, tab.pole_multiples,
                   tab.amp_coef, tab.grid_start_rad_s, tab.grid_step_rad_s, H, omega, dtheta, env)
    return env


def test_the_start_represents_the_state_exactly(tables, sde24):
    """Re(V c e^{i phi}) = x0 for the start (any state, phase and speed)."""
    rng = np.random.default_rng(3)
    x0 = rng.normal(size=sde24.n_states)
    c, g = tables.start(x0, np.array([1.234]), 6.0 * RPM)
    x = (tables.V[g] @ c[0] * np.exp(1.234j)).real
    np.testing.assert_allclose(x, x0, rtol=0, atol=1e-8 * np.abs(x0).max())   # the eigenvectors' conditioning


def test_a_steady_state_starts_at_its_harmonic_amplitude(tables, sde24):
    """The steady response's state at 6.6 rpm, Re(z* e^{i phi}) at several phases, starts the envelope
    at the harmonic amplitude (the harmonic solve, 1 %) and it stays there (1e-6)."""
    w = 6.6 * RPM
    g = tables.grid_index(w)
    f = tables.amp_coef[0, 0] + tables.amp_coef[0, 1] * w * w
    z_ss = tables.V[g] @ (-tables.b[g, 0] * f / (tables.lam[g] - 1j * tables.pole_multiples[0] * w))
    ref = harmonic_response(sde24, np.array([w])).amplitude_n[0]
    big = ref > 0.05 * ref.max()
    for phi in (0.0, 1.0, 2.5):
        c, g = tables.start((z_ss * np.exp(1j * phi)).real, np.array([phi]), w)
        env = _run(tables, c, g, np.full(40, w), np.full(40, w * H))
        np.testing.assert_allclose(env[0][big], ref[big], rtol=0.01)
        np.testing.assert_allclose(env, np.broadcast_to(env[0], env.shape), rtol=1e-6, atol=1e-3)


@pytest.mark.parametrize("rpm", [3.0, 6.6, 10.0])
def test_a_held_speed_settles_on_the_harmonic_amplitude(tables, sde24, rpm):
    """Closed form: at a held speed the envelope tends to |C (i p w - A)^-1 B U|, the harmonic solve
    (rotor_twin.analysis.harmonic), within 1 % (the grid speed's eigenvalues; the detuning is exact)."""
    w = rpm * RPM
    c, g = tables.start(np.zeros(sde24.n_states), np.zeros(1), w)
    k = int(400.0 / H)                                    # >> the slowest mode's decay time
    env = _run(tables, c, g, np.full(k, w), np.full(k, w * H))
    ref = harmonic_response(sde24, np.array([w])).amplitude_n[0]
    big = ref > 0.05 * ref.max()
    np.testing.assert_allclose(env[-1][big], ref[big], rtol=0.01)


def test_the_envelope_follows_the_full_resolution_run_through_the_resonances(tables, sde24, spec):
    """Against the 0.5 ms kernel (TwinCore, plant mode) along the same speed history: the paper's
    start-up from 15 s to 45 s (through 6.6 rpm in a few seconds, then to 11 rpm): the largest force
    over each 1 s window within 5 % of the run's largest force, for every bearing channel."""
    core = TwinCore(sde24, 5e-4, 25.7 * RPM, driveline=spec, mode="plant")
    _, wind = load_wind_scenario("config/scenarios/paper_ramp.yaml")
    step = int(H * 1e9)
    core.anchor(0, 0.0, 0.0)
    core.record_steps = True
    snap, peaks, theta = None, [], []
    for k in range(1, int(45.0 / H) + 1):
        if k - 1 == int(15.0 / H):
            snap = core.snapshot()
            theta.append(core.driveline_batch.theta_rad)
        out = core.advance(k * step, wind_m_s=(wind.at((k - 1) * H), wind.at(k * H)))
        if snap is not None:
            peaks.append(np.abs(out.step_forces_n).max(axis=0))
            theta.append(core.driveline_batch.theta_rad)
    dth = np.diff(theta)
    c, g = tables.start(snap.x, snap.phase_rad, snap.omega_rad_s)
    env = _run(tables, c, g, dth / H, dth)
    true = np.array(peaks)
    n = true.shape[0] // 20
    tw = true[:n * 20].reshape(n, 20, -1).max(axis=1)
    ew = env[:n * 20].reshape(n, 20, -1).max(axis=1)
    assert true.max() > 30e3                              # it does pass through the exceedances
    np.testing.assert_array_less(np.abs(ew - tw).max(axis=0), 0.05 * tw.max(axis=0) + 100.0)
