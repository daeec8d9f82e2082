"""The four shaft models behind one interface (issue 2): exactness and accuracy checks."""
import numpy as np
import pytest

from rotor_twin.analysis import harmonic_response
from rotor_twin.modal import undamped_modes
from rotor_twin.reduction import build_reduced, craig_bampton_model, lumped_model

RPM = np.pi / 30


def reduced_frequencies(sys_at):
    w2 = np.linalg.eigvals(np.linalg.solve(sys_at.M, sys_at.K))
    return np.sort(np.sqrt(np.abs(w2.real)))


def test_lumped_table_reproduces_the_model_at_any_speed(rotor):
    lm = lumped_model(rotor)
    for w in np.array([0.2, 1.0, 1.7, 3.3, 7.9, 10.0, 14.0]) * RPM:
        s = lm.at(w)
        np.testing.assert_allclose(s.K, rotor.stiffness(w), rtol=0, atol=1e-12 * np.abs(s.K).max())
        np.testing.assert_allclose(s.C, rotor.damping(w), rtol=0, atol=1e-12 * np.abs(s.C).max())


def test_sde_reproduces_full_frequencies_at_reference_speeds(rotor, sde24):
    for w, f_tracked in zip(sde24.speeds_rad_s, sde24.info["frequencies_hz"]):
        f_sde = reduced_frequencies(sde24.at(w)) / (2 * np.pi)
        full = undamped_modes(rotor.stiffness(w), rotor.M, 60).frequencies_hz
        np.testing.assert_allclose(np.sort(f_tracked), f_sde, rtol=1e-6)
        # each kept mode is one of the full model's modes
        for f in f_sde:
            assert np.min(np.abs(full / f - 1)) < 1e-6


def test_sde_interpolation_error_between_reference_speeds_is_bounded(rotor, sde24):
    """Measured: 0.46 % worst over the first 20 frequencies (24-mode default model); bound 1 %."""
    worst = 0.0
    speeds = sde24.speeds_rad_s
    for a, b in zip(speeds, speeds[1:]):
        for t in (0.25, 0.5, 0.75):
            w = a + t * (b - a)
            f_sde = reduced_frequencies(sde24.at(w))[:20]
            f_full = 2 * np.pi * undamped_modes(rotor.stiffness(w), rotor.M, 20).frequencies_hz
            worst = max(worst, float(np.abs(f_sde / f_full - 1).max()))
    assert worst < 0.01, worst


def test_craig_bampton_with_all_inner_modes_equals_full_model(rotor):
    cb = craig_bampton_model(rotor, rotor.n_dof)
    for w in np.array([0.5, 2.0, 8.6]) * RPM:
        f_cb = reduced_frequencies(cb.at(w))
        f_full = 2 * np.pi * undamped_modes(rotor.stiffness(w), rotor.M).frequencies_hz
        np.testing.assert_allclose(f_cb[:60], np.sort(f_full)[:60], rtol=1e-8)


def test_craig_bampton_static_modes_and_dof_count(rotor, spec):
    cb = build_reduced(spec, "cb", 20)
    assert cb.n == 20 and cb.info["n_static"] == 20 and cb.info["n_inner"] == 0
    T = cb.info["T"]
    # static modes: unit displacement of one interface DOF, zero inner forces (K_ss T_s + K_sp = 0)
    inner = np.setdiff1d(np.arange(rotor.n_dof), [4 * i + j for i in (0, 25, 30, 40, 50) for j in range(4)])
    np.testing.assert_allclose((rotor.K_shaft @ T)[inner], 0.0, atol=1e-6 * np.abs(rotor.K_shaft).max())


@pytest.mark.parametrize("speed_rpm", [1.0, 2.5, 5.0, 10.0])
def test_harmonic_full_and_sde40_agree_at_reference_speeds(spec, speed_rpm):
    full = harmonic_response(build_reduced(spec, "lumped"), [speed_rpm * RPM]).amplitude_n[0]
    sde = harmonic_response(build_reduced(spec, "sde", 40), [speed_rpm * RPM]).amplitude_n[0]
    np.testing.assert_allclose(sde, full, rtol=0.01)


def test_static_modes_fail_away_from_their_nominal_speed(spec, rotor):
    """The paper's point: modes frozen at 4.3 rpm are right at 4.3 rpm and wrong at 10 rpm.

    Measured (40 modes): bearing forces agree within 0.1 % at 4.3 rpm; at 10 rpm they are off by
    up to 10.5 % (bearing 3, x) and the fifth frequency is 7.9 % low.
    """
    full = build_reduced(spec, "lumped")
    static = build_reduced(spec, "static", 40)

    def ratio(w):
        return harmonic_response(static, [w]).amplitude_n[0] / harmonic_response(full, [w]).amplitude_n[0]

    at_nominal, at_10 = ratio(4.3 * RPM), ratio(10 * RPM)
    assert np.abs(at_nominal - 1).max() < 0.005
    assert np.abs(at_10 - 1).max() > 0.08
    f_static = reduced_frequencies(static.at(10 * RPM))[:8]
    f_full = 2 * np.pi * undamped_modes(rotor.stiffness(10 * RPM), rotor.M, 8).frequencies_hz
    assert abs(f_static[4] / f_full[4] - 1) > 0.05


def test_every_method_gives_the_same_interface(spec):
    for method, dof in (("lumped", 40), ("static", 12), ("sde", 12), ("cb", 24)):
        m = build_reduced(spec, method, dof)
        s = m.at(7.0 * RPM)
        n = m.n
        assert s.K.shape == s.C.shape == s.G.shape == (n, n)
        assert s.F.shape == (n, 2) and s.Yq.shape == s.Yv.shape == (8, n)
        assert m.dof_count == dof
        assert len(m.bearing_labels) == 8 and m.bearing_z_m == (0.0, 5.0, 8.0, 10.0)


def test_system_at_speed_is_built_by_name_and_keeps_k_and_g_apart(rotor):
    """K and G have the same shape: the table at a speed must be K's and G's, not swapped."""
    from rotor_twin.reduction import SystemAtSpeed
    lm = lumped_model(rotor)
    w = lm.speeds_rad_s[1]
    s = lm.at(w)
    np.testing.assert_array_equal(s.K, lm.K[1])
    np.testing.assert_array_equal(s.G, lm.G[1])
    assert not np.array_equal(s.K, s.G)
    with pytest.raises(TypeError):
        SystemAtSpeed(s.M, s.C, s.K, s.G, s.F, s.Yq, s.Yv)


def test_from_rotor_fills_excitation_and_bearings_for_every_method(spec, rotor):
    for method, dof in (("lumped", 40), ("static", 12), ("sde", 12), ("cb", 24)):
        m = build_reduced(spec, method, dof)
        assert m.excitation == spec.excitation
        assert m.bearing_labels == tuple(rotor.bearing_labels())
        assert m.bearing_z_m == tuple(b.z_m for b in rotor.bearings)
        assert len(m.dof_labels) == m.n
