"""The shaft kernel against a verbatim copy of the kernel it replaced (issue 10: identical to 1e-12).

``_kernel_before_i10.py`` is the row-major kernel as it was on main before the rewrite; the new
kernel changes the order of the sums only.  Its forces and peaks agree with the old kernel's to
1e-12 of each channel's maximum.  Its states agree to rounding, which an ill-conditioned basis
(Craig-Bampton) amplifies beyond 1e-12: there the check is against the same recurrence in extended
precision, where the new kernel must be as accurate as the old one.
"""
import _kernel_before_i10 as old
import numpy as np
import pytest
from helpers import small_model

from rotor_twin.driveline import load_wind_scenario, simulate_driveline
from rotor_twin.sim.discrete import discretize
from rotor_twin.sim.extended import EXTENDED_MANTISSA_BITS, extended_steps, relative_errors
from rotor_twin.sim.kernel import band_arrays, minimal_steps, shaft_steps

RPM = np.pi / 30




@pytest.fixture(scope="module")
def trajectory(spec):
    _, wind = load_wind_scenario("config/scenarios/paper_ramp.yaml")
    dl = simulate_driveline(spec, wind, 1e-3, 40.0)
    return dl.omega_rad_s[20000:36000], dl.theta_rad[20000:36000]      # the climb through the force peak


def inputs(disc, om, theta):
    (e,) = disc.model.excitation                  # the shipped model's one source: the old kernel's (k,) inputs
    return np.mod(e.pole_multiple * theta + e.phase_rad, 2 * np.pi), disc.model.excitation_amplitude(om)[:, 0]


def run(kernel, disc, om, theta, levels, decimate=3, decimate_q=5, **kw):
    ph, amp = inputs(disc, om, theta)
    k, m, n2 = om.size, disc.m, disc.n_state
    x = np.zeros(n2)
    y = np.zeros(((k + decimate - 1) // decimate, m))
    q = np.zeros(((k + decimate_q - 1) // decimate_q, n2))
    mx, mn, ab = np.full(m, -np.inf), np.full(m, np.inf), np.zeros(m)
    W = np.ascontiguousarray(disc.W) if kernel is old.shaft_steps else disc.W
    kernel(W, disc.grid_start_rad_s, disc.grid_step_rad_s, x, om, ph, amp, y, q, decimate, decimate_q, mx, mn, ab,
           levels, **kw)
    return x, y, q, mx, mn, ab


def component_error(a, ref):
    """Worst column (state, force channel) of max |a - ref| over that column's max |ref|."""
    return relative_errors(np.reshape(a, np.shape(ref)), ref)[1]


CASES = [("sde", 8), ("static", 8), ("cb", 8), ("lumped", 40), ("cm", 24)]


@pytest.mark.parametrize("method,dof", CASES)
@pytest.mark.parametrize("levels", [128, 0])
def test_kernel_equals_the_previous_kernel(spec, trajectory, method, dof, levels):
    """Forces, force series and peaks to 1e-12 of each channel's maximum; states to 1e-12 of their maximum
    (all but Craig-Bampton, whose states the next test checks against extended precision)."""
    om, theta = trajectory
    disc = discretize(small_model(spec, method, dof), 1e-3, om.max(), om.min(), elastic=True)
    ref = run(old.shaft_steps, disc, om, theta, levels)
    variants = [run(shaft_steps, disc, om, theta, levels)]
    if disc.band is not None:                      # block-diagonal path of the same tables
        variants.append(run(shaft_steps, disc, om, theta, levels, band=disc.band))
    for x, y, q, *peaks in variants:
        assert component_error(y, ref[1]) <= 1e-12
        for a, b in zip(peaks, ref[3:]):
            assert component_error(a, b) <= 1e-12
        if method != "cb":          # its states differ by 1.4e-12 here, 1.6e-11 on the full model
            for a, b in ((x, ref[0]), (q, ref[2])):
                assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()


@pytest.mark.parametrize("method,dof", CASES)
def test_kernel_is_as_accurate_as_the_previous_kernel(spec, trajectory, method, dof):
    """Against the recurrence in extended precision, per state and per force channel, the new kernel's
    error is at most twice the old kernel's (both are rounding: their orders of summation differ)."""
    if EXTENDED_MANTISSA_BITS <= 52:
        pytest.skip("numpy's longdouble is no wider than float64 on this platform")
    om, theta = trajectory
    om, theta = om[::2].copy(), theta[::2].copy()          # 8000 steps: the extended-precision loop is Python
    disc = discretize(small_model(spec, method, dof), 1e-3, om.max(), om.min(), elastic=True)
    q_ref, y_ref = extended_steps(disc.W, disc.grid_start_rad_s, disc.grid_step_rad_s, om, *inputs(disc, om, theta))
    err = {}
    for name, kernel in (("old", old.shaft_steps), ("new", shaft_steps)):
        _, y, q, *_ = run(kernel, disc, om, theta, 128, decimate=1, decimate_q=1)
        err[name] = component_error(q, q_ref), component_error(y, y_ref)
    for new, prev in zip(err["new"], err["old"]):
        assert new <= 2 * prev + 1e-15
        assert new <= 1e-6                                  # rounding, not a different recurrence


def test_minimal_loop_is_the_same_product(spec):
    """The benchmark's limit does the kernel's product: one step of it equals W z."""
    disc = discretize(small_model(spec, "cm", 24), 1e-3, 1.0, 0.5)
    T = np.ascontiguousarray(disc.Wc[1])
    z = np.random.default_rng(0).standard_normal(T.shape[0])
    for band in (disc.band, None):
        out = minimal_steps(T, z, 1, *band_arrays(band, disc.n_state))
        np.testing.assert_allclose(out[:disc.n_state], (T.T @ z)[:disc.n_state], rtol=1e-12,
                                   atol=1e-12 * np.abs(T).max())


def test_the_accuracy_tool_prints_its_table(tmp_path):
    """``tools/bench/kernel_accuracy.py`` (docs/validation.md quotes it): old kernel on two targets, new, extended."""
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    tool = root / "tools" / "bench" / "kernel_accuracy.py"
    out = subprocess.run([sys.executable, str(tool), str(root / "config" / "turbine_10mw.yaml"), "--cases", "sde:8",
                          "--steps", "3000"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    rows = [line for line in out.stdout.splitlines() if line.startswith("| sde8 |")]
    assert [r.split("|")[2].strip() for r in rows] == ["states", "forces", "peak magnitudes"]
    for r in rows:
        cells = [c.strip() for c in r.split("|")[3:-1]]
        assert len(cells) == 5
        assert all(float(v) < 1e-10 for c in cells for v in c.split(" / "))


@pytest.mark.parametrize("method,dof", [("sde", 8), ("cm", 24)])
def test_peaks_are_the_extremes_of_every_step_merged_with_the_given_ones(spec, trajectory, method, dof):
    """The kernel tracks two running extremes and derives max |F| at the end: it must equal the
    per-step definition, NaN steps skipped, merged with the peaks passed in, unchanged for 0 steps."""
    om, theta = trajectory
    om, theta = om[:3001].copy(), theta[:3001].copy()
    disc = discretize(small_model(spec, method, dof), 1e-3, om.max(), om.min(), elastic=True)
    ph, amp = inputs(disc, om, theta)
    amp = np.array(amp, dtype=float)
    amp[1000:1003] = np.nan                   # NaN outputs from step 1000 on (the state turns NaN)
    m, n2 = disc.m, disc.n_state
    for k in (0, 1, 2, 999, 1001, 3001):
        for start in ((np.full(m, -np.inf), np.full(m, np.inf), np.zeros(m)),
                      (np.full(m, 5e4), np.full(m, -5e4), np.full(m, 7e4)),
                      (np.full(m, np.nan), np.full(m, np.nan), np.full(m, np.nan))):
            mx, mn, ab = (a.copy() for a in start)
            y = np.zeros((k, m))
            shaft_steps(disc.W, disc.grid_start_rad_s, disc.grid_step_rad_s, np.zeros(n2), om[:k], ph[:k], amp[:k],
                        y, np.zeros((0, n2)), 1, 1, mx, mn, ab, 128)
            e_mx, e_mn, e_ab = (a.copy() for a in start)
            for row in y:                         # the definition, step by step
                for r, v in enumerate(row):
                    e_mx[r] = v if v > e_mx[r] else e_mx[r]
                    e_mn[r] = v if v < e_mn[r] else e_mn[r]
                    e_ab[r] = abs(v) if abs(v) > e_ab[r] else e_ab[r]
            for a, b in ((mx, e_mx), (mn, e_mn), (ab, e_ab)):
                assert a.tobytes() == b.tobytes()
