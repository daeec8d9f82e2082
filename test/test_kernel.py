"""The shaft kernel against a verbatim copy of the kernel it replaced (issue 10: identical to 1e-12).

``_kernel_before_i10.py`` is the row-major kernel as it was on main before the rewrite; the new
kernel changes the order of the sums only, so its outputs, peaks and states agree to rounding.
"""
import _kernel_before_i10 as old
import numpy as np
import pytest

from rotor_twin.driveline import load_wind_scenario, simulate_driveline
from rotor_twin.model import build_rotor
from rotor_twin.reduction import cm_model, lumped_model, sde_model
from rotor_twin.sim.discrete import discretize
from rotor_twin.sim.kernel import band_arrays, minimal_steps, shaft_steps

RPM = np.pi / 30


def small_model(spec, method, dof):
    """The default model on a 10-element mesh (fast to build; the kernel sees the same structure)."""
    rotor = build_rotor(spec, 10)
    refs = [s * RPM for s in spec.reductions.sde_reference_speeds_rpm]
    if method == "lumped":
        return lumped_model(rotor)
    if method == "sde":
        return sde_model(rotor, dof, refs)
    return cm_model(rotor, dof, refs)


@pytest.fixture(scope="module")
def trajectory(spec):
    _, wind = load_wind_scenario("config/scenarios/paper_ramp.yaml")
    dl = simulate_driveline(spec, wind, 1e-3, 40.0)
    return dl.omega_rad_s[20000:36000], dl.theta_rad[20000:36000]      # the climb through the force peak


def run(kernel, disc, om, theta, levels, **kw):
    e = disc.model.excitation
    ph = np.mod(e.pole_multiple * theta + e.phase_rad, 2 * np.pi)
    amp = disc.model.excitation_amplitude(om)
    k, m, n2 = om.size, disc.m, disc.n_state
    x = np.zeros(n2)
    y = np.zeros(((k + 2) // 3, m))
    q = np.zeros(((k + 4) // 5, n2))
    mx, mn, ab = np.full(m, -np.inf), np.full(m, np.inf), np.zeros(m)
    W = np.ascontiguousarray(disc.W) if kernel is old.shaft_steps else disc.W
    kernel(W, disc.grid_start_rad_s, disc.grid_step_rad_s, x, om, ph, amp, y, q, 3, 5, mx, mn, ab, levels, **kw)
    return x, y, q, mx, mn, ab


@pytest.mark.parametrize("method,dof", [("sde", 8), ("lumped", 40), ("cm", 24)])
@pytest.mark.parametrize("levels", [128, 0])
def test_kernel_equals_the_previous_kernel(spec, trajectory, method, dof, levels):
    om, theta = trajectory
    disc = discretize(small_model(spec, method, dof), 1e-3, om.max(), om.min(), elastic=True)
    ref = run(old.shaft_steps, disc, om, theta, levels)
    variants = [run(shaft_steps, disc, om, theta, levels)]
    if disc.band is not None:                      # block-diagonal path of the same tables
        variants.append(run(shaft_steps, disc, om, theta, levels, band=disc.band))
    for new in variants:
        for a, b in zip(new, ref):
            scale = np.abs(b).max()
            assert np.abs(a - b).max() <= 1e-12 * scale


def test_minimal_loop_is_the_same_product(spec):
    """The benchmark's limit does the kernel's product: one step of it equals W z."""
    disc = discretize(small_model(spec, "cm", 24), 1e-3, 1.0, 0.5)
    T = np.ascontiguousarray(disc.Wc[1])
    z = np.random.default_rng(0).standard_normal(T.shape[0])
    out = minimal_steps(T, z, 1, *band_arrays(disc.band, disc.n_state))
    np.testing.assert_allclose(out[:disc.n_state], (T.T @ z)[:disc.n_state], rtol=1e-12, atol=1e-12 * np.abs(T).max())
