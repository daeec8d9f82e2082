"""Eigen-solve, bi-orthonormalisation, MAC and mode tracking (issue 2)."""
import numpy as np
import pytest

from rotor_twin.modal import mac, match_modes, track_modes, undamped_modes

RPM = np.pi / 30


@pytest.mark.parametrize("speed_rpm", [1.0, 4.3, 10.0])
def test_left_right_vectors_are_biorthonormal(rotor, speed_rpm):
    K = rotor.stiffness(speed_rpm * RPM)
    m = undamped_modes(K, rotor.M, 40)
    np.testing.assert_allclose(m.L.T @ rotor.M @ m.R, np.eye(40), atol=1e-8)
    kmod = m.L.T @ K @ m.R
    scale = np.abs(m.omega2).max()
    np.testing.assert_allclose(kmod, np.diag(m.omega2), atol=1e-8 * scale)
    # they really are left and right eigenvectors of the non-symmetric problem
    assert np.abs(K - K.T).max() > 1e6        # K_xy != K_yx: left != right
    res_r = K @ m.R - rotor.M @ m.R * m.omega2
    res_l = m.L.T @ K - (m.L.T @ rotor.M) * m.omega2[:, None]
    assert np.abs(res_r).max() < 1e-8 * np.abs(K @ m.R).max()
    assert np.abs(res_l).max() < 1e-8 * np.abs(m.L.T @ K).max()


def test_degenerate_pairs_are_biorthonormal():
    """Isotropic case: every frequency is a double root; the cut must not split a pair."""
    rng = np.random.default_rng(0)
    a = rng.normal(size=(5, 5))
    k1 = a @ a.T + 5 * np.eye(5)
    K = np.kron(k1, np.eye(2))
    M = np.eye(10)
    for n in range(1, 10):
        m = undamped_modes(K, M, n)
        np.testing.assert_allclose(m.L.T @ M @ m.R, np.eye(n), atol=1e-10)


def test_mac_identifies_same_and_orthogonal_shapes():
    A = np.eye(4)[:, :2]
    B = np.column_stack([2.0 * A[:, 1], -A[:, 0]])
    np.testing.assert_allclose(mac(A, B), [[0, 1], [1, 0]], atol=1e-15)
    perm, vals = match_modes(A, B)
    assert list(perm) == [1, 0] and np.allclose(vals, 1.0)


def crossing_system(s):
    """Three DOFs: mode 'a' (DOF 0) rises with s and crosses the fixed modes 'b' (DOF 1) and 'c' (DOF 2)."""
    K = np.diag([1.0 + 3.0 * s, 2.0, 3.5])
    return K, np.eye(3)


def test_tracking_follows_a_frequency_crossing():
    speeds = np.linspace(0.0, 1.0, 6)            # k_a goes 1 -> 4: passes 2 (s = 1/3) and 3.5 (s = 5/6)

    def solve(s, n):
        K, M = crossing_system(s)
        return undamped_modes(K, M, n)

    tr = track_modes(solve, speeds, n_keep=3, n_buffer=0, max_inserted=0)
    f2 = (2 * np.pi * tr.frequencies_hz) ** 2
    np.testing.assert_allclose(f2[:, 0], 1.0 + 3.0 * tr.speeds_rad_s, rtol=1e-12)   # identity 'a' kept
    np.testing.assert_allclose(f2[:, 1], 2.0, rtol=1e-12)
    np.testing.assert_allclose(f2[:, 2], 3.5, rtol=1e-12)
    # ... while sorting by frequency would have swapped them
    sorted_first = [np.argmax(np.abs(undamped_modes(*crossing_system(s), 1).R[:, 0])) for s in speeds]
    assert sorted_first[0] == 0 and sorted_first[-1] == 1
    assert np.all(tr.mac_min > 0.999)
    # signs are aligned: each tracked vector has a positive projection on its predecessor
    for a, b in zip(tr.modes, tr.modes[1:]):
        assert np.all(np.einsum("ij,ij->j", a.R, b.R) > 0)


def test_weak_match_inserts_intermediate_speeds():
    """Mode shapes that turn by 60 degrees between two speeds (MAC cos^2 60 = 0.25) force midpoints
    until neighbouring speeds differ by <= 18.4 degrees (MAC >= 0.9)."""
    def solve(s, n):
        t = np.pi / 3 * s
        R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        return undamped_modes(R @ np.diag([1.0, 3.0]) @ R.T, np.eye(2), n)

    tr = track_modes(solve, [0.0, 1.0], n_keep=2, n_buffer=0, mac_threshold=0.9, max_inserted=20)
    assert len(tr.inserted_rad_s) >= 3          # 60 deg needs at least 4 steps of < 18.4 deg
    assert np.all(tr.mac_min >= 0.9)
    np.testing.assert_allclose(tr.mac_min, np.cos(np.pi / 3 * np.diff(tr.speeds_rad_s)) ** 2, rtol=1e-10)
    np.testing.assert_allclose((2 * np.pi * tr.frequencies_hz[:, 0]) ** 2, 1.0)   # identity followed
    # without refinement the two endpoints are ambiguous: the best assignment swaps the modes
    # (MAC sin^2 60 = 0.75) and is flagged as weak
    untracked = track_modes(solve, [0.0, 1.0], n_keep=2, n_buffer=0, mac_threshold=0.9, max_inserted=0)
    assert untracked.mac_min[0] == pytest.approx(0.75)


def test_default_model_tracked_modes_mac_at_least_0_9(sde24):
    assert np.all(sde24.info["mac_min"] >= 0.9), sde24.info["mac_min"]
