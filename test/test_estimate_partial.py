"""Partial sample rows, the per-sample gate, nis_dof and snapshots of rotor_twin.estimate.KalmanEstimator.

Sources: a textbook Kalman filter written here in plain numpy (update with the rows H_s and block
R_s of the sensors that have a sample, Joseph form; Kalman 1960) for ``full``; for ``steady`` the
gain formula of the issue, K_s = P H_s^T (H_s P H_s^T + R_s)^-1 with P the blended steady-state
prior; the Riccati fixed point that the exact filter reaches without a sensor (subset tables).
The plant: the two-DOF oscillator of test/estimate_util.py with a third sensor (a velocity sum),
so that subsets of two sensors have a full innovation covariance.
"""
from dataclasses import dataclass

import numpy as np
import pytest
from estimate_util import TwoDofPlant, simulate_linear

from rotor_twin.estimate import (
    KalmanEstimator,
    NoiseSettings,
    build_tables,
    rotation,
    speed_grid,
    window_nis_fraction,
)
from rotor_twin.estimate.tables import subset_tables

DT = 2e-3
TWO_PI = 2 * np.pi
NOISE = NoiseSettings(model_error=0.05, amplitude_walk_per_sqrt_s=0.05, initial_amplitude_std=0.5)
W = TWO_PI * 2.7                     # between grid speeds: every map is a blend


@dataclass(frozen=True)
class ThreeSensorPlant(TwoDofPlant):
    """Accelerations x, y and the velocity sum qx' + qy' [m/s]."""

    noise: tuple = (1e-2, 2e-2, 5e-4)

    @property
    def sensor_labels(self):
        return ("ax", "ay", "vxy")

    def sensor_maps(self, omega):
        Cs, Ds = super().sensor_maps(omega)
        return np.vstack([Cs, [0.0, 1.0, 0.0, 1.0]]), np.vstack([Ds, np.zeros(2)])


@pytest.fixture(scope="module")
def plant():
    return ThreeSensorPlant()


@pytest.fixture(scope="module")
def tables(plant):
    return build_tables(plant, DT, speed_grid(TWO_PI * 2.0, TWO_PI * 4.0, TWO_PI * 0.5), NOISE)


@pytest.fixture(scope="module")
def run_data(plant, tables):
    """2000 steps of the linear model itself at W, with absent samples: each one with probability 0.3,
    whole rows, an inf and a NaN run of one sensor."""
    n = 2000
    theta = 0.4 + W * DT * np.arange(n)
    zs, Y = simulate_linear(tables, W, n, np.r_[np.zeros(4), 1.2, 0.3], np.random.default_rng(7))
    rng = np.random.default_rng(8)
    Y[rng.random(Y.shape) < 0.3] = np.nan
    Y[500:520] = np.nan
    Y[700, 1] = np.inf
    Y[900:1300, 2] = np.nan
    return theta, Y


def _blend(tables, w):
    j, t = tables.weights(w)
    return lambda a: (1 - t) * a[j] + t * a[j + 1]


def _reference_full(tables, w, theta0, Y):
    """The exact Kalman filter with the sensors that have a sample, written out (module docstring)."""
    est0 = KalmanEstimator(tables, "full", w, theta0)
    z, P = est0.z.copy(), est0.P.copy()
    bl = _blend(tables, w)
    F, H, Hf, Q, R = bl(tables.F), bl(tables.H), bl(tables.Hf), bl(tables.Q), tables.R
    f, fstd, nis = np.empty((len(Y), 2)), np.empty((len(Y), 2)), np.full(len(Y), np.nan)
    for k, y in enumerate(Y):
        u = np.isfinite(y)
        if u.any():
            Hs, Rs = H[u], R[np.ix_(u, u)]
            S = Hs @ P @ Hs.T + Rs
            K = P @ Hs.T @ np.linalg.inv(S)
            nu = y[u] - Hs @ z
            z = z + K @ nu
            IKH = np.eye(len(z)) - K @ Hs
            P = IKH @ P @ IKH.T + K @ Rs @ K.T
            nis[k] = nu @ np.linalg.solve(S, nu)
        f[k], fstd[k] = Hf @ z, np.sqrt(np.diag(Hf @ P @ Hf.T))
        z, P = F @ z, F @ P @ F.T + Q
    return f, fstd, nis


def _reference_steady(tables, w, theta0, Y):
    """Blended steady-state gains on full rows; K_s from the blended prior on partial rows (module docstring)."""
    z = KalmanEstimator(tables, "steady", w, theta0).z.copy()
    bl = _blend(tables, w)
    F, H, Hf, R, Kb, Pm, Pp = (bl(tables.F), bl(tables.H), bl(tables.Hf), tables.R, bl(tables.K),
                               bl(tables.P_prior), tables.P_post)
    j, t = tables.weights(w)
    fvar_full = (1 - t) * np.einsum("ij,jk,ik->i", tables.Hf[j], Pp[j], tables.Hf[j]) + \
        t * np.einsum("ij,jk,ik->i", tables.Hf[j + 1], Pp[j + 1], tables.Hf[j + 1])
    f, fstd, nis = np.empty((len(Y), 2)), np.empty((len(Y), 2)), np.full(len(Y), np.nan)
    for k, y in enumerate(Y):
        u = np.isfinite(y)
        fvar = fvar_full
        if u.all():
            nu = y - H @ z
            z = z + Kb @ nu
            nis[k] = nu @ bl(tables.S_inv) @ nu
        elif u.any():
            Hs, Rs = H[u], R[np.ix_(u, u)]
            S = Hs @ Pm @ Hs.T + Rs
            K = Pm @ Hs.T @ np.linalg.inv(S)
            nu = y[u] - Hs @ z
            z = z + K @ nu
            nis[k] = nu @ np.linalg.solve(S, nu)
            fvar = np.diag(Hf @ (Pm - K @ S @ K.T) @ Hf.T)
        f[k], fstd[k] = Hf @ z, np.sqrt(fvar)
        z = F @ z
    return f, fstd, nis


def _run(est, theta, Y, chunk=100):
    """Run in chunks (as the node does), the batches concatenated per field."""
    parts = [est.run(np.full(len(theta[k:k + chunk]), W), theta[k:k + chunk], Y[k:k + chunk])
             for k in range(0, len(theta), chunk)]
    return {f: np.concatenate([getattr(p, f) for p in parts]) for f in parts[0].__dataclass_fields__}


def test_full_variant_with_partial_rows_is_the_exact_filter(tables, run_data):
    theta, Y = run_data
    out = _run(KalmanEstimator(tables, "full", W, theta[0]), theta, Y)
    f, fstd, nis = _reference_full(tables, W, theta[0], Y)
    np.testing.assert_allclose(out["forces_n"], f, rtol=0, atol=1e-12 * np.abs(f).max())
    np.testing.assert_allclose(out["force_std_n"], fstd, rtol=1e-12)
    np.testing.assert_allclose(out["nis"], nis, rtol=1e-10, atol=1e-12)
    fin = np.isfinite(Y)
    np.testing.assert_array_equal(out["used"], fin)
    assert not out["rejected"].any()
    np.testing.assert_array_equal(out["nis_dof"], fin.sum(axis=1))
    assert np.array_equal(np.isnan(out["nis"]), out["nis_dof"] == 0)
    np.testing.assert_array_equal(np.isfinite(out["innovations"]), fin)


def test_steady_variant_with_partial_rows_takes_the_gain_of_the_blended_prior(tables, run_data):
    theta, Y = run_data
    out = _run(KalmanEstimator(tables, "steady", W, theta[0]), theta, Y)
    f, fstd, nis = _reference_steady(tables, W, theta[0], Y)
    np.testing.assert_allclose(out["forces_n"], f, rtol=0, atol=1e-11 * np.abs(f).max())
    np.testing.assert_allclose(out["force_std_n"], fstd, rtol=1e-10)
    np.testing.assert_allclose(out["nis"], nis, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(out["nis_dof"], np.isfinite(Y).sum(axis=1))
    # a missing sensor makes the step's covariance larger than the full row's, never smaller
    part = (out["nis_dof"] > 0) & (out["nis_dof"] < 3)
    full = out["nis_dof"] == 3
    assert np.all(out["force_std_n"][part].min(axis=0) > out["force_std_n"][full].max(axis=0) * (1 - 1e-12))


@pytest.mark.parametrize("variant", ["steady", "full"])
def test_the_gate_rejects_an_outlier_and_keeps_a_one_sigma_sample(tables, variant):
    n, k0, i0 = 600, 400, 1
    theta = W * DT * np.arange(n)
    z0 = KalmanEstimator(tables, variant, W, 0.0).z         # data started where the filter starts
    _, Y = simulate_linear(tables, W, n, z0, np.random.default_rng(2))
    base = _run(KalmanEstimator(tables, variant, W, 0.0, gate_sigma=5.0), theta, Y)
    assert not base["rejected"].any() and base["used"].all()
    # the prior innovation variance S_ii of sensor i0 at k0: steady blended, full from the step's P
    if variant == "steady":
        bl = _blend(tables, W)
        S = bl(np.einsum("gij,gjk,glk->gil", tables.H, tables.P_prior, tables.H)) + tables.R
    else:
        est = KalmanEstimator(tables, variant, W, 0.0)
        est.run(np.full(k0, W), theta[:k0], Y[:k0])
        H = _blend(tables, W)(tables.H)
        S = H @ est.P @ H.T + tables.R
    y_pred = Y[k0, i0] - base["innovations"][k0, i0]
    for sigmas, rejected in ((50.0, True), (1.0, False), (-4.9, False)):
        Yo = Y.copy()
        Yo[k0, i0] = y_pred + sigmas * np.sqrt(S[i0, i0])
        est = KalmanEstimator(tables, variant, W, 0.0, gate_sigma=5.0)
        out = _run(est, theta, Yo)
        assert out["rejected"][k0, i0] == rejected and out["used"][k0, i0] != rejected
        assert out["rejected"].sum() == int(rejected) and out["nis_dof"][k0] == 3 - int(rejected)
        if rejected:                   # the state as if the sample had not come
            Yn = Y.copy()
            Yn[k0, i0] = np.nan
            ref = _run(KalmanEstimator(tables, variant, W, 0.0, gate_sigma=5.0), theta, Yn)
            for key in ("forces_n", "force_std_n", "a", "nis"):
                np.testing.assert_array_equal(out[key], ref[key])
            np.testing.assert_allclose(out["innovations"][k0, i0], 50.0 * np.sqrt(S[i0, i0]), rtol=1e-9)
        else:
            np.testing.assert_allclose(out["innovations"][k0, i0], sigmas * np.sqrt(S[i0, i0]), rtol=1e-9)
            assert np.abs(out["forces_n"][k0 + 1:] - base["forces_n"][k0 + 1:]).max() > 0


def test_non_finite_samples_are_absent_not_rejected(tables):
    n = 50
    theta = W * DT * np.arange(n)
    Y = np.zeros((n, 3))
    Y[10] = [np.inf, np.nan, -np.inf]
    Y[20, 1] = np.nan
    for variant in ("steady", "full"):
        out = _run(KalmanEstimator(tables, variant, W, 0.0, gate_sigma=1e3), theta, Y)   # inf fails any gate
        assert not out["rejected"][[10, 20]].any()
        assert out["nis_dof"][10] == 0 and np.isnan(out["nis"][10]) and out["nis_dof"][20] == 2
        assert np.all(np.isfinite(out["forces_n"]))
    with pytest.raises(ValueError, match="gate_sigma"):
        KalmanEstimator(tables, "steady", gate_sigma=0.0)
    with pytest.raises(ValueError, match="gate_sigma"):
        KalmanEstimator(tables, "steady", gate_sigma=np.nan)


@pytest.mark.parametrize("variant,settle", [("steady", 0), ("steady", 300), ("full", 0)])
def test_restore_a_snapshot_and_rerun_bitwise(tables, run_data, variant, settle):
    theta, Y = run_data
    est = KalmanEstimator(tables, variant, W, theta[0], settle_steps=settle, gate_sigma=4.0)
    est.run(np.full(200, W), theta[:200], Y[:200])
    snap = est.snapshot()
    assert not snap.z.flags.writeable and not snap.P.flags.writeable
    first = est.run(np.full(300, W), theta[200:500], Y[200:500])
    est.run(np.full(100, W), theta[500:600], Y[500:600] * 3.0)            # move on with other data
    est.restore(snap)
    assert est.settle_left == max(settle - 200, 0)
    again = est.run(np.full(300, W), theta[200:500], Y[200:500])
    for f in first.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(first, f), getattr(again, f))
    est.z[:] = 0.0                                                         # the snapshot is a copy
    assert np.any(snap.z != 0.0)


def test_a_stale_sensor_takes_the_subset_steady_state(tables):
    """Without sensor 2 the exact filter converges to the Riccati solution of sensors 0 and 1; set_active
    gives the steady variant those gains and covariances."""
    g = 2
    w = tables.speeds_rad_s[g]
    n = 20000
    theta = w * DT * np.arange(n)
    Y = np.zeros((n, 3))
    Y[:, 2] = np.nan
    est = KalmanEstimator(tables, "full", w, 0.0)
    est.run(np.full(n, w), theta, Y)
    sub = subset_tables(tables, [True, True, False])
    np.testing.assert_allclose(est.P, sub.P_prior[g], rtol=1e-5, atol=1e-7 * np.abs(est.P).max())
    assert sub.sensor_labels == ("ax", "ay") and sub.K.shape == (tables.n_grid, tables.n_aug, 2)
    rng = np.random.default_rng(1)
    Yr = rng.normal(0.0, 1e-2, (400, 3))
    st = KalmanEstimator(tables, "steady", w, 0.0)
    st.set_active([True, True, False])
    out = st.run(np.full(400, w), theta[:400], Yr)
    assert not out.used[:, 2].any() and not out.rejected.any()
    np.testing.assert_array_equal(out.nis_dof, 2)
    fstd = np.sqrt(np.einsum("ij,jk,ik->i", tables.Hf[g], sub.P_post[g], tables.Hf[g]))
    np.testing.assert_allclose(out.force_std_n[-1], fstd, rtol=1e-12)
    z = KalmanEstimator(tables, "steady", w, 0.0).z
    for k in range(3):                                       # the subset's own steady gain, step by step
        nu = Yr[k, :2] - sub.H[g] @ z
        z = tables.F[g] @ (z + sub.K[g] @ nu)
    three = KalmanEstimator(tables, "steady", w, 0.0)
    three.set_active([True, True, False])
    three.run(np.full(3, w), theta[:3], Yr[:3])
    np.testing.assert_allclose(three.z, z, rtol=1e-12, atol=1e-15)
    st.set_active([True, True, True])
    again = st.run(np.full(10, w), theta[:10], Yr[:10])
    np.testing.assert_array_equal(again.nis_dof, 3)
    st.set_active([False, False, False])
    none = st.run(np.full(10, w), theta[:10], Yr[:10])
    assert np.all(none.nis_dof == 0) and np.all(np.isnan(none.nis)) and not none.used.any()
    assert not st.active.any()
    with pytest.raises(ValueError, match="mask"):
        st.set_active([True, False])


def test_window_fraction_judges_each_window_by_its_degrees_of_freedom(tables, run_data):
    """NIS of the model's own data with absent samples: chi-square with nis_dof per step."""
    n = 60000
    theta = W * DT * np.arange(n)
    _, Y = simulate_linear(tables, W, n, np.r_[np.zeros(4), 1.0, 0.0], np.random.default_rng(12))
    Y[np.random.default_rng(13).random(Y.shape) < 0.4] = np.nan
    out = KalmanEstimator(tables, "full", W, 0.0).run(np.full(n, W), theta, Y)
    frac, means = window_nis_fraction(out.nis[5000:], 100, 3, dof=out.nis_dof[5000:])
    assert 0.9 <= frac <= 0.99, frac
    assert abs(means.mean() - 1) < 0.03, means.mean()


@pytest.mark.parametrize("variant", ["steady", "full"])
def test_the_gate_is_off_while_settling(plant, tables, variant):
    """A filter started far from the data (x = 0 against a running response, excitation x 1.3 at + 45 deg)
    is locked out by its gate, unless the gate waits for the settling steps."""
    n, burn = 1500, 3000
    theta = W * DT * (burn + np.arange(n))
    b0 = rotation(plant.phase) @ (1.3 * np.array([np.cos(0.8), np.sin(0.8)]))
    _, Y = simulate_linear(tables, W, burn + n, np.r_[np.zeros(4), b0], np.random.default_rng(4))
    Y = Y[burn:]
    locked = _run(KalmanEstimator(tables, variant, W, theta[0], gate_sigma=5.0), theta, Y)
    settled = _run(KalmanEstimator(tables, variant, W, theta[0], settle_steps=500, gate_sigma=5.0), theta, Y)
    assert locked["rejected"][:500].mean() > 0.5 and not settled["rejected"][:500].any()
    np.testing.assert_array_equal(settled["nis_dof"][:500], 3)
    assert settled["rejected"][500:].mean() < 1e-3
