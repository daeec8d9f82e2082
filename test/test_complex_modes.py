"""Speed-dependent complex (state-space) modes, ``cm`` (issue 10).

Sources: the full model's damped eigenvalues from an independent QZ solve of the pencil
(E, A_hat) (rotor_twin solves a rescaled standard problem instead), its frequency-domain
response, and the exact discretisation of the full model through a constructed overdamped
transition.  Tolerances: eigenvalues 1e-6 relative and harmonic response with every mode 1e-8
(rounding only: the model is then the full one in another basis); the transition test compares
against the full model with the same speed-table interpolation error bound as the blocks' own.
"""
import numpy as np
import pytest
import scipy.linalg as sla

from rotor_twin.analysis import harmonic_response
from rotor_twin.config import parse_model
from rotor_twin.model import build_rotor
from rotor_twin.reduction import METHODS, build_reduced, lumped_model
from rotor_twin.reduction.complex_modes import cm_model
from rotor_twin.sim.discrete import discretize
from rotor_twin.sim.shaft import run_shaft

RPM = np.pi / 30


@pytest.fixture(scope="module")
def cm40(spec):
    return build_reduced(spec, "cm", 40)


def full_eigenvalues(rotor, w):
    """QZ of the pencil (E, A_hat), balanced by diagonal scalings to energy units on both sides.

    Unbalanced, the QZ roots of this model carry errors up to 1e-2 relative (the stiff, light
    rotation DOFs make |A| ~ 1e11 1/s^2 against roots of 5-1e4 1/s); balanced, they agree with
    the rescaled standard solve rotor_twin uses to ~1e-8 and have 1e4 times smaller residuals.
    """
    n = rotor.n_dof
    K, M = rotor.stiffness(w), rotor.M
    Z, I = np.zeros((n, n)), np.eye(n)
    A = np.block([[Z, I], [-K, -(rotor.damping(w) + w * rotor.G)]])
    E = np.block([[I, Z], [Z, M]])
    right = np.concatenate([1 / np.sqrt(np.diag(K)), 1 / np.sqrt(np.diag(M))])
    left = np.concatenate([np.sqrt(np.diag(K)), 1 / np.sqrt(np.diag(M))])
    return sla.eigvals(left[:, None] * A * right[None, :], left[:, None] * E * right[None, :])


def test_cm_is_a_method_with_states_counted_first_order(cm40):
    assert "cm" in METHODS
    assert cm40.method == "cm" and cm40.n_states == 40 and cm40.dof_count == 40
    assert sum(d for _, d in cm40.blocks) == 40
    assert max(d for _, d in cm40.blocks) <= 4


def test_eigenvalues_at_every_table_speed_equal_the_full_model(spec, cm40):
    """Each block's eigenvalues are roots of the full damped, gyroscopic model (QZ, 1e-6 relative)."""
    rotor = build_rotor(spec)
    for s, w in enumerate(cm40.speeds_rad_s):
        full = full_eigenvalues(rotor, w)
        lam = np.linalg.eigvals(cm40.Lam[s])
        rel = [np.min(np.abs(full - z)) / abs(z) for z in lam]
        assert max(rel) < 1e-6, (w / RPM, max(rel))
        # and they are the lowest 40 by modulus at the first speed (pairs whole)
    first = np.sort(np.abs(full_eigenvalues(rotor, cm40.speeds_rad_s[0])))[:40]
    np.testing.assert_allclose(np.sort(np.abs(np.linalg.eigvals(cm40.Lam[0]))), first, rtol=1e-6)


def small_rotor_spec(c_rows=(300.0, 300.0, 300.0), pole_multiple=200):
    """A 1 m shaft in 2 elements on two damped spring bearings whose damping follows ``c_rows``."""
    rows = [1.0, 2.0, 3.0]
    table = {"speed_rpm": rows, "kxx": [1e5] * 3, "kxy": [2e4] * 3, "kyx": [-2e4] * 3, "kyy": [1.5e5] * 3,
             "dxx": list(c_rows), "dxy": [0.0] * 3, "dyx": [0.0] * 3, "dyy": list(c_rows)}
    data = {"name": "small", "shaft": {"length_m": 1.0, "n_elements": 2, "outer_diameter_m": 0.05,
                                        "inner_diameter_m": 0.0,
                                        "material": {"density_kg_m3": 7800.0, "youngs_modulus_pa": 2e11}},
            "disks": [{"z_m": 0.5, "mass_kg": 20.0, "id_kg_m2": 0.5, "ip_kg_m2": 0.8}],
            "bearings": [{"name": f"b{i + 1}", "z_m": z, "model": "table", "table": table,
                          "tilt_stiffness_n_m_rad": 100.0, "tilt_damping_n_m_s_rad": 10.0}
                         for i, z in enumerate((0.0, 1.0))],
            "damping": {"alpha_1_s": 0.1, "beta_s": 1e-6, "beta_on_bearings": False},
            "excitation": {"z_m": 0.5, "pole_multiple": pole_multiple, "amplitude_n": 100.0, "law": "constant"},
            "reductions": {"sde_reference_speeds_rpm": rows, "static_nominal_speed_rpm": 2.0}}
    return parse_model(data)


def test_harmonic_response_with_every_mode_equals_the_full_model():
    """All states kept: the residual vanishes and cm is the full model in another basis (1e-8)."""
    rotor = build_rotor(small_rotor_spec((300.0, 1500.0, 600.0)))
    cm = cm_model(rotor, 2 * rotor.n_dof, [1 * RPM, 2 * RPM, 3 * RPM])
    full = lumped_model(rotor)
    speeds = cm.speeds_rad_s
    a, b = harmonic_response(cm, speeds), harmonic_response(full, speeds)
    np.testing.assert_allclose(a.amplitude_n, b.amplitude_n, rtol=1e-8)
    np.testing.assert_allclose(a.elastic_amplitude_n, b.elastic_amplitude_n, rtol=1e-8)
    assert np.abs(cm.Dz).max() < 1e-8 * np.abs(b.amplitude_n).max() / 100.0


def test_cm40_harmonic_response_is_within_0p1_percent_of_lumped_200(spec, cm40):
    """The quasi-static residual makes the truncation error small where the paper's peak is."""
    speeds = cm40.speeds_rad_s[(cm40.speeds_rad_s > 4 * RPM) & (cm40.speeds_rad_s <= 12.5 * RPM)]
    a = harmonic_response(cm40, speeds)
    b = harmonic_response(build_reduced(spec, "lumped", 200), speeds)
    assert np.max(np.abs(a.amplitude_n / b.amplitude_n - 1)) < 1e-3


def test_overdamped_pair_transition_is_integrated_without_a_jump():
    """Bearing damping rises through critical and falls back: a pair becomes two real roots and returns.

    The two roots are one 2 x 2 cluster in a basis carried across the exceptional points; the
    transient through both transitions follows the full model's exact discretisation, and no
    step changes the force by more than the full model's largest step change.
    """
    rotor = build_rotor(small_rotor_spec((300.0, 9000.0, 300.0)))
    full = lumped_model(rotor)
    dt = 1e-3
    t = np.arange(0.0, 6.0, dt)
    om = (0.5 + 3.0 * t / t[-1]) * RPM
    theta = np.concatenate([[0.0], np.cumsum(0.5 * dt * (om[1:] + om[:-1]))])
    yf = run_shaft(discretize(full, dt, om.max(), om.min(), grid_step_rad_s=0.01 * RPM), om, theta).forces_n
    scale = np.abs(yf).max()
    jump_full = np.abs(np.diff(yf, axis=0)).max()
    errors = []
    for h_rpm in (0.025, 0.0125):
        cm = cm_model(rotor, 2 * rotor.n_dof, [], speeds_rad_s=np.arange(0.5, 3.5001, h_rpm) * RPM, max_inserted=0)
        lam = cm.info["eigenvalues"]                      # (speeds, states), block order
        n_real = np.sum(np.abs(lam.imag) < 1e-9 * np.abs(lam), axis=1)
        assert n_real.min() < n_real.max() and n_real[0] == n_real[-1]   # pairs turn overdamped and back

        def turns_real(a, d, lam=lam):
            real = np.abs(lam[:, a:a + d].imag) < 1e-9 * np.abs(lam[:, a:a + d])
            return d >= 2 and not real[0].any() and real.all(axis=1).any()
        assert any(turns_real(a, d) for a, d in cm.blocks)   # one cluster holds a pair through both points
        y = run_shaft(discretize(cm, dt, om.max(), om.min(), grid_step_rad_s=0.01 * RPM), om, theta).forces_n
        assert np.abs(np.diff(y, axis=0)).max() <= 1.01 * jump_full          # no jump
        errors.append(np.abs(y - yf).max() / scale)
    # the only error left is the linear interpolation of the blocks between table speeds
    assert errors[1] < 0.6 * errors[0] and errors[1] < 3e-3, errors


def test_blended_one_step_maps_are_contractive_at_every_grid_interval(cm40):
    """Energy-orthonormal blocks: every tabulated and every blended one-step map has norm < 1."""
    disc = discretize(cm40, 1e-3, 13 * RPM)
    N = disc.n_state
    Phi = disc.W[:, :N, :N]
    worst = 0.0
    for g in range(disc.n_grid):
        for t in (0.0, 0.5, 1.0):
            if g == disc.n_grid - 1 and t:
                continue
            P = Phi[g] if t == 0.0 else (1 - t) * Phi[g] + t * Phi[g + 1]
            worst = max(worst, max(np.linalg.norm(P[a:a + d, a:a + d], 2) for a, d in cm40.blocks))
    assert worst < 1.0
    # the maps are block diagonal: nothing outside the blocks
    mask = np.zeros((N, N), dtype=bool)
    for a, d in cm40.blocks:
        mask[a:a + d, a:a + d] = True
    assert not np.any(Phi[:, ~mask])


def test_cm_state_count_must_be_sensible(spec):
    from rotor_twin.config import ConfigError
    with pytest.raises(ConfigError, match="first-order states"):
        build_reduced(spec, "cm", 1)
