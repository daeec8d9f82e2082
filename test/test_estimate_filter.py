"""rotor_twin.estimate on a two-DOF oscillator whose discretisation is known in closed form.

Sources: the closed-form one-step map of a damped oscillator and the exponential integral of a
rotating input (test/estimate_util.py); the Riccati recursion iterated to its fixed point
(Kalman 1960), independent of scipy's solver; the chi-square consistency tests of Bar-Shalom, Li and
Kirubarajan (2001), section 5.4.
"""
import numpy as np
import pytest
from estimate_util import TwoDofPlant, simulate_linear

from rotor_twin.estimate import (
    KalmanEstimator,
    NoiseSettings,
    amplitude_std_after,
    build_tables,
    exact_step_maps,
    rotation,
    speed_grid,
    window_nis_fraction,
)

DT = 2e-3
TWO_PI = 2 * np.pi
NOISE = NoiseSettings(model_error=0.05, amplitude_walk_per_sqrt_s=0.05, initial_amplitude_std=0.5)


@pytest.fixture(scope="module")
def plant():
    return TwoDofPlant()


@pytest.fixture(scope="module")
def tables(plant):
    return build_tables(plant, DT, speed_grid(TWO_PI * 2.0, TWO_PI * 4.0, TWO_PI * 0.5), NOISE)


def _own_augmented(plant, w):
    """The augmented system written out in the test from the closed-form pieces (module docstring of .tables)."""
    Phi, Gam = plant.step_maps(w, DT)
    F0 = plant.F
    Cs, Ds = plant.sensor_maps(w)
    F = np.zeros((6, 6))
    F[:4, :4] = Phi
    F[:4, 4:] = Gam * F0
    c, s = np.cos(plant.p * w * DT), np.sin(plant.p * w * DT)
    F[4:, 4:] = [[c, -s], [s, c]]
    H = np.hstack([Cs, Ds * F0])
    Q = np.zeros((6, 6))
    Q[:4, :4] = NOISE.model_error ** 2 * F0 ** 2 * Gam @ Gam.T
    Q[:4, :4] += 1e-12 * Q[:4, :4].diagonal().max() * np.eye(4)
    Q[4:, 4:] = NOISE.amplitude_walk_per_sqrt_s ** 2 * DT * np.eye(2)
    return F, H, Q, np.diag(plant.sensor_noise_std ** 2)


@pytest.mark.parametrize("w", [0.0, 1.0, TWO_PI * 3.0, 200.0])
def test_exact_step_maps_match_the_closed_form(plant, w):
    A, B = plant.continuous()
    Phi, Gam = exact_step_maps(A, B, plant.orders, w, DT)
    Phi0, Gam0 = plant.step_maps(w, DT)
    np.testing.assert_allclose(Phi, Phi0, rtol=0, atol=1e-12 * np.abs(Phi0).max())
    np.testing.assert_allclose(Gam, Gam0, rtol=0, atol=1e-10 * np.abs(Gam0).max())


def test_steady_gain_is_the_fixed_point_of_the_riccati_recursion(plant, tables):
    for g in (0, tables.n_grid - 1):
        F, H, Q, R = _own_augmented(plant, tables.speeds_rad_s[g])
        np.testing.assert_allclose(tables.F[g], F, atol=1e-13)
        np.testing.assert_allclose(tables.H[g], H, atol=1e-12 * np.abs(H).max())
        np.testing.assert_allclose(tables.Q[g], Q, rtol=1e-12, atol=1e-30)
        P = Q.copy()
        for it in range(200000):  # noqa: B007 (checked after the loop)
            S = H @ P @ H.T + R
            Pn = F @ (P - P @ H.T @ np.linalg.solve(S, H @ P)) @ F.T + Q
            done = np.abs(Pn - P).max() <= 1e-14 * np.abs(P).max()
            P = 0.5 * (Pn + Pn.T)
            if done:
                break
        assert it < 199999, "the Riccati recursion did not converge"
        K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
        np.testing.assert_allclose(tables.K[g], K, rtol=1e-6, atol=1e-8 * np.abs(K).max())
        np.testing.assert_allclose(tables.P_prior[g], P, rtol=1e-6, atol=1e-8 * np.abs(P).max())


def test_full_variant_converges_to_the_steady_state_gain(tables):
    g = 2
    w = tables.speeds_rad_s[g]
    est = KalmanEstimator(tables, "full", w, 0.0)
    n = 20000
    theta = w * DT * np.arange(n)
    est.run(np.full(n, w), theta, np.zeros((n, 2)))      # P does not depend on the data
    P = est.P
    np.testing.assert_allclose(P, tables.P_prior[g], rtol=1e-5, atol=1e-7 * np.abs(P).max())
    H, R = tables.H[g], tables.R
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    np.testing.assert_allclose(K, tables.K[g], rtol=1e-5, atol=1e-7 * np.abs(K).max())


def test_stationary_frame_states_give_the_filter_written_in_the_excitation_frame(plant, tables):
    """The filter on b = R(phi) a (time-invariant) equals a textbook filter on a itself, whose maps carry
    R(p theta_k) and change every step, when the walk and the initial spread of a are isotropic."""
    w = TWO_PI * 2.7                 # between grid speeds: both filters use the blended maps
    n = 3000
    theta = 0.4 + w * DT * np.arange(n)
    zs, Y = simulate_linear(tables, w, n, np.r_[np.zeros(4), rotation(plant.phase + 0.4) @ [1.2, 0.3]],
                            np.random.default_rng(3))
    est = KalmanEstimator(tables, "full", w, theta[0])
    out = est.run(np.full(n, w), theta, Y)
    j, t = tables.weights(w)
    Fb, Hb, Qb = ((1 - t) * a[j] + t * a[j + 1] for a in (tables.F, tables.H, tables.Q))
    z = np.r_[np.zeros(4), 1.0, 0.0]
    P = est_P0 = KalmanEstimator(tables, "full", w, theta[0]).P.copy()
    assert np.allclose(est_P0[4:, 4:], NOISE.initial_amplitude_std ** 2 * np.eye(2))
    a_own = np.empty((n, 2))
    for k in range(n):
        Rk = np.eye(6)
        Rk[4:, 4:] = rotation(plant.p * theta[k] + plant.phase)
        H = Hb @ Rk
        S = H @ P @ H.T + tables.R
        K = P @ H.T @ np.linalg.inv(S)
        z = z + K @ (Y[k] - H @ z)
        P = P - K @ S @ K.T
        a_own[k] = z[4:]
        Rn = np.eye(6)
        Rn[4:, 4:] = rotation(plant.p * (theta[k] + w * DT) + plant.phase)
        F = np.linalg.inv(Rn) @ Fb @ Rk                 # a_{k+1} = a_k + walk; x sees Gamma F R(phi_k) a_k
        z = F @ z
        P = F @ P @ F.T + np.linalg.inv(Rn) @ Qb @ np.linalg.inv(Rn).T
    np.testing.assert_allclose(out.a[:, 0, :], a_own, rtol=0, atol=1e-9)


def test_nis_and_estimation_errors_are_consistent_on_data_of_the_model(plant, tables):
    g = 2
    w = tables.speeds_rad_s[g]
    n = 100000                     # 200 s
    theta = w * DT * np.arange(n)
    a_true0 = np.array([1.3 * np.cos(0.8), 1.3 * np.sin(0.8)])
    zs, Y = simulate_linear(tables, w, n, np.r_[np.zeros(4), rotation(plant.phase) @ a_true0],
                            np.random.default_rng(11))
    burn = 5000
    for variant in ("steady", "full"):
        out = KalmanEstimator(tables, variant, w, theta[0]).run(np.full(n, w), theta, Y)
        frac, means = window_nis_fraction(out.nis[burn:], 100, 2)
        assert 0.9 <= frac <= 0.99, (variant, frac)
        assert abs(means.mean() / 2 - 1) < 0.02, means.mean()
        # estimation errors against the covariance the filter reports (forces through Hf P Hf^T)
        f_true = zs @ tables.Hf[g].T
        r = ((out.forces_n - f_true) / out.force_std_n)[burn:]
        np.testing.assert_array_less(np.abs(r.var(axis=0) - 1), 0.25)
        phi = plant.p * theta + plant.phase
        bc, bs = zs[:, 4], zs[:, 5]
        a_c = np.cos(phi) * bc + np.sin(phi) * bs
        a_s = -np.sin(phi) * bc + np.cos(phi) * bs
        e_amp = (np.hypot(a_c, a_s) * plant.F - out.amplitude_n[:, 0]) / out.amplitude_std_n[:, 0]
        d_ph = np.angle(np.exp(1j * (np.arctan2(a_s, a_c) + plant.phase - out.phase_rad[:, 0])))
        e_ph = d_ph / out.phase_std_rad[:, 0]
        for e in (e_amp, e_ph):
            assert abs(e[burn:].var() - 1) < 0.35, (variant, e[burn:].var())


def test_a_wrong_noise_model_fails_the_nis_test(plant, tables):
    """The same data filtered by a filter that believes the sensors twice as good: NIS far out of its band."""
    from dataclasses import replace
    g = 2
    w = tables.speeds_rad_s[g]
    n = 20000
    theta = w * DT * np.arange(n)
    zs, Y = simulate_linear(tables, w, n, np.r_[np.zeros(4), 1.0, 0.0], np.random.default_rng(5))
    wrong = build_tables(replace(plant, noise=tuple(0.5 * s for s in plant.noise)), DT, tables.speeds_rad_s, NOISE)
    frac, means = window_nis_fraction(KalmanEstimator(wrong, "steady", w, 0.0).run(np.full(n, w), theta, Y).nis[5000:],
                                      100, 2)
    assert frac < 0.2 and means.mean() > 2.5


def test_amplitude_is_unobservable_at_rest_and_observable_in_motion(plant):
    """PBH: at 0 rpm a static force gives no acceleration; compare the harmonic Cramer-Rao std with the
    observability Gramian of the augmented system summed step by step."""
    tb = build_tables(plant, DT, [0.0, TWO_PI * 3.0], NOISE)
    assert list(tb.identified[:, 0]) == [False, True]
    assert np.isinf(amplitude_std_after(plant, 0.0, DT, 10.0)[0]) or amplitude_std_after(plant, 0.0, DT, 10.0)[0] > 1e6
    w = TWO_PI * 3.0
    F, H, R = tb.F[1], tb.H[1], tb.R
    W = np.zeros((6, 6))
    M = np.eye(6)
    Ri = np.linalg.inv(R)
    ratios = []
    k_done = 0
    for T in (20.0, 100.0):
        for _ in range(int(T / DT) - k_done):
            W += M.T @ H.T @ Ri @ H @ M
            M = F @ M
        k_done = int(T / DT)
        std_gram = np.sqrt(np.diag(np.linalg.inv(W)[4:, 4:]))   # Cramer-Rao bound of b (x0 unknown too)
        ratios.append(std_gram / amplitude_std_after(plant, w, DT, T)[0])
    # the harmonic formula is the long-horizon limit: the unknown initial state costs a transient's worth
    assert np.all(ratios[0] > 1) and np.all(np.abs(ratios[1] - 1) < 0.3 * np.abs(ratios[0] - 1)), ratios
    assert np.all(np.abs(ratios[1] - 1) < 0.03), ratios
    F0 = tb.F[0]
    lam_rank = np.linalg.matrix_rank(np.vstack([np.eye(6) - F0, tb.H[0]]), tol=1e-9 * np.abs(tb.H[0]).max())
    assert lam_rank < 6                       # PBH at lambda = 1: not observable at rest


def test_held_source_keeps_its_estimate(plant):
    """At a speed where the source is not identified the amplitude estimate is held, and the filter runs."""
    tb = build_tables(plant, DT, [0.0, TWO_PI * 3.0], NOISE)
    for variant in ("steady", "full"):
        est = KalmanEstimator(tb, variant, 0.0, 0.0)
        out = est.run(np.zeros(500), np.zeros(500), np.random.default_rng(0).normal(0, 1e-2, (500, 2)))
        np.testing.assert_allclose(out.a[:, 0, :], np.tile([1.0, 0.0], (500, 1)), atol=1e-12)
        assert np.all(np.isfinite(out.forces_n)) and np.all(np.isfinite(out.nis))


def test_missing_samples_predict_only(tables):
    w = tables.speeds_rad_s[1]
    Y = np.full((50, 2), np.nan)
    for variant in ("steady", "full"):
        est = KalmanEstimator(tables, variant, w, 0.0)
        z0 = est.z.copy()
        out = est.run(np.full(50, w), w * DT * np.arange(50), Y)
        assert np.all(np.isnan(out.nis)) and np.all(np.isnan(out.innovations))
        j, t = tables.weights(w)
        F = (1 - t) * tables.F[j] + t * tables.F[j + 1]
        np.testing.assert_allclose(est.z, np.linalg.matrix_power(F, 50) @ z0, atol=1e-12)


def test_bad_input_is_refused_with_the_key(tables):
    with pytest.raises(ValueError, match="model_error"):
        NoiseSettings(model_error=-1.0)
    with pytest.raises(ValueError, match="amplitude_walk_per_sqrt_s"):
        NoiseSettings(amplitude_walk_per_sqrt_s=0.0)
    with pytest.raises(ValueError, match="variant"):
        KalmanEstimator(tables, "ukf")
    with pytest.raises(ValueError, match="y: expected"):
        KalmanEstimator(tables).run(np.zeros(3), np.zeros(3), np.zeros((3, 5)))


def test_sparse_and_dense_transition_products_agree(tables):
    """The steady loop's two products of the transition (column form, nonzeros only) give the same estimates."""
    w = TWO_PI * 2.6
    n = 400
    theta = w * DT * np.arange(n)
    Y = np.random.default_rng(9).normal(0.0, 1e-2, (n, 2))
    dense = KalmanEstimator(tables, "steady", w, 0.0)
    sparse = KalmanEstimator(tables, "steady", w, 0.0)
    sparse.sparse = not dense.sparse
    a, b = dense.run(np.full(n, w), theta, Y), sparse.run(np.full(n, w), theta, Y)
    np.testing.assert_allclose(a.forces_n, b.forces_n, rtol=1e-12, atol=1e-12 * np.abs(a.forces_n).max())
    np.testing.assert_allclose(a.a, b.a, rtol=0, atol=1e-12)


def test_estimate_imports_only_the_layers_below_it():
    """rotor_twin.estimate sits above config, model, reduction, sim and below monitor, fatigue, twin: no ROS."""
    import ast
    from pathlib import Path
    allowed = {"config", "model", "reduction", "sim", "units", "_jit"}
    pkg = Path(__file__).resolve().parent.parent / "rotor_twin" / "estimate"
    for path in sorted(pkg.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level >= 2:
                top = (node.module or "").split(".")[0]
                assert top in allowed, f"{path.name} imports ..{node.module}"
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                assert not (node.module or "").startswith(("rotor_twin", "rclpy")), f"{path.name}: {node.module}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    assert a.name.split(".")[0] in {"numpy", "scipy"}, f"{path.name} imports {a.name}"


def test_settling_with_the_full_update_then_steady_gains(plant, tables):
    """settle_steps: the first steps are those of the full variant, the rest steady gains from that state."""
    w = TWO_PI * 2.6
    n = 600
    theta = w * DT * np.arange(n)
    Y = np.random.default_rng(4).normal(0.0, 1e-2, (n, 2))
    full = KalmanEstimator(tables, "full", w, 0.0).run(np.full(n, w), theta, Y)
    hyb = KalmanEstimator(tables, "steady", w, 0.0, settle_steps=250)
    parts = [hyb.run(np.full(100, w), theta[k:k + 100], Y[k:k + 100]) for k in range(0, n, 100)]
    a = np.concatenate([p.a for p in parts])
    np.testing.assert_allclose(a[:250], full.a[:250], rtol=0, atol=1e-12)
    ref = KalmanEstimator(tables, "full", w, 0.0)
    ref.run(np.full(250, w), theta[:250], Y[:250])
    cont = KalmanEstimator(tables, "steady", w, 0.0)
    cont.z = ref.z.copy()
    np.testing.assert_allclose(a[250:], cont.run(np.full(n - 250, w), theta[250:], Y[250:]).a, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="settle_steps"):
        KalmanEstimator(tables, "steady", settle_steps=-1)
