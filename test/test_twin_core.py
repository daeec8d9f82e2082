"""The twin's ROS-free core against the transient engine (issue 4, offline validation without ROS)."""
import numpy as np
import pytest

from rotor_twin.driveline import load_wind_scenario, simulate_driveline
from rotor_twin.reduction import build_reduced
from rotor_twin.sim.transient import simulate
from rotor_twin.twin.core import TwinCore

RPM = np.pi / 30


@pytest.fixture(scope="module")
def setup(spec):
    _, wind = load_wind_scenario("config/scenarios/paper_ramp.yaml")
    model = build_reduced(spec, "sde", 20)
    ref = simulate(spec, "sde", 20, wind, dt_s=1e-3, t_end_s=40.0, model=model, elastic=False)
    return wind, model, ref


def ref_peak(ref):
    return np.maximum(ref.peak_max_n, -ref.peak_min_n)


def test_plant_mode_reproduces_simulate(spec, setup):
    """Wind held over each 10 ms tick (as a 100 Hz topic delivers it) instead of interpolated."""
    wind, model, ref = setup
    core = TwinCore(model, 1e-3, 25.7 * RPM, driveline=spec, mode="plant")
    peak = np.zeros(8)
    for j in range(1, 4001):
        out = core.advance(j * 10_000_000, wind_m_s=float(wind.at((j - 1) * 0.01)))
        peak = np.maximum(peak, out.peak_abs_n)
    np.testing.assert_allclose(peak[2:4], ref_peak(ref)[2:4], rtol=1e-3)
    assert core.t_s == pytest.approx(40.0)


def test_follow_mode_reproduces_simulate(spec, setup):
    wind, model, ref = setup
    dl = simulate_driveline(spec, wind, 1e-3, 40.0)
    core = TwinCore(model, 1e-3, 25.7 * RPM, mode="follow")
    peak = np.zeros(8)
    for j in range(4000):
        out = core.advance((j + 1) * 10_000_000, omega_rad_s=float(dl.omega_rad_s[10 * j]))
        peak = np.maximum(peak, out.peak_abs_n)
    np.testing.assert_allclose(peak[2:4], ref_peak(ref)[2:4], rtol=1e-3)


def test_late_ticks_lose_no_simulated_time(setup):
    _, model, _ = setup
    core = TwinCore(model, 5e-4, 25.7 * RPM)
    steps = [core.advance(t, omega_rad_s=1.0).steps for t in (10_000_000, 20_000_000, 73_100_000, 80_000_000)]
    assert steps == [20, 20, 106, 14]                 # floor(t / dt) - previous: 0.0731 s is step 146.2
    assert core.t_ns == 80_000_000
    out = core.advance(100_000_000_000, omega_rad_s=1.0)    # beyond max_catch_up_s: skip ahead on the grid
    assert core.resets == 1 and out.steps == core.max_steps and core.t_ns == 100_000_000_000


def test_wall_clock_time_steps_exactly_as_time_from_zero(setup):
    """Integer ns: at 1.7e18 ns (wall-clock stamps) the grid, the step counts and the outputs are those at 0."""
    _, model, _ = setup
    start = 1_700_000_000_123_456_789
    runs = []
    for t0 in (0, start):
        core = TwinCore(model, 5e-4, 25.7 * RPM)
        core.anchor(t0)
        outs = [core.advance(t0 + j * 50_000_000 + (j % 3) * 1_234, omega_rad_s=1.0) for j in range(1, 41)]
        assert all((o.t_ns - t0) % 500_000 == 0 for o in outs)           # exactly on the step grid
        assert outs[-1].t_s == pytest.approx(2.0, abs=1e-12)              # seconds since the epoch
        runs.append(outs)
    assert [o.steps for o in runs[0]] == [o.steps for o in runs[1]]
    assert [o.t_ns for o in runs[1]] == [o.t_ns + start for o in runs[0]]
    np.testing.assert_array_equal(runs[0][-1].forces_n, runs[1][-1].forces_n)


def test_outputs_stay_finite_and_match_the_kernel(setup):
    _, model, _ = setup
    core = TwinCore(model, 5e-4, 25.7 * RPM)
    for j in range(1, 200):
        out = core.advance(j * 10_000_000, omega_rad_s=0.9)
    assert np.all(np.isfinite(out.forces_n)) and np.all(np.isfinite(out.q))
    s = model.at(0.9)
    np.testing.assert_allclose(out.forces_n, s.Yq @ out.q + s.Yv @ out.qdot, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("mode", ["follow", "plant"])
def test_the_step_history_holds_the_speed_and_angle_each_step_was_integrated_with(spec, setup, mode):
    """What the live estimator reads (rotor_twin.twin.estimation): at each tick's first step the
    history holds the speed and angle the core ended the previous tick with, within a held tick the
    angle advances omega dt a step, and it forgets all but the last steps it was asked to keep."""
    _, model, _ = setup
    core = TwinCore(model, 1e-3, 25.7 * RPM, driveline=spec, mode=mode, initial_speed_rad_s=8.0 * RPM)
    core.keep_history(50)
    ends = []
    for j in range(1, 41):
        speed = {"omega_rad_s": (8.0 + 0.1 * j) * RPM} if mode == "follow" else {"wind_m_s": 9.0}
        core.advance(j * 10_000_000, **speed)
        ends.append((core.t_ns, core.omega_rad_s, core.theta_rad))
    h = core.history
    for (t, w, th), (_, w1, _) in zip(ends[-5:-1], ends[-4:]):
        omega, theta = h.at([t, t + 1_000_000])
        assert theta[0] == th
        if mode == "follow":
            assert omega[0] == w1 and theta[1] == pytest.approx(th + w1 * 1e-3, abs=1e-12)
        else:
            assert omega[0] == pytest.approx(w, rel=1e-12)
    assert h.first_ns >= core.t_ns - (50 + core.max_steps) * 1_000_000 and h.end_ns == core.t_ns
    with pytest.raises(ValueError, match="outside the kept steps"):
        h.at([core.t_ns])
