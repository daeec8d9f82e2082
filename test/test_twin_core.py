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
    for t in np.arange(1, 4001) * 0.01:
        out = core.advance(t, wind_m_s=float(wind.at(t - 0.01)))
        peak = np.maximum(peak, out.peak_abs_n)
    np.testing.assert_allclose(peak[2:4], ref_peak(ref)[2:4], rtol=1e-3)
    assert core.t_s == pytest.approx(40.0)


def test_follow_mode_reproduces_simulate(spec, setup):
    wind, model, ref = setup
    dl = simulate_driveline(spec, wind, 1e-3, 40.0)
    core = TwinCore(model, 1e-3, 25.7 * RPM, mode="follow")
    peak = np.zeros(8)
    for j, t in enumerate(np.arange(1, 4001) * 0.01):
        peak = np.maximum(peak, core.advance(t, omega_rad_s=float(dl.omega_rad_s[10 * j])).peak_abs_n)
    np.testing.assert_allclose(peak[2:4], ref_peak(ref)[2:4], rtol=1e-3)


def test_late_ticks_lose_no_simulated_time(setup):
    _, model, _ = setup
    core = TwinCore(model, 5e-4, 25.7 * RPM)
    steps = [core.advance(t, omega_rad_s=1.0).steps for t in (0.01, 0.02, 0.0731, 0.08)]
    assert steps == [20, 20, 106, 14]                 # floor(t / dt) - previous: 0.0731 s is step 146.2
    assert core.t_s == pytest.approx(0.08, abs=1e-12)
    out = core.advance(100.0, omega_rad_s=1.0)        # a jump beyond max_catch_up_s restarts the clock
    assert core.resets == 1 and out.steps == core.max_steps and core.t_s == pytest.approx(100.0)


def test_outputs_stay_finite_and_match_the_kernel(setup):
    _, model, _ = setup
    core = TwinCore(model, 5e-4, 25.7 * RPM)
    for t in np.arange(1, 200) * 0.01:
        out = core.advance(t, omega_rad_s=0.9)
    assert np.all(np.isfinite(out.forces_n)) and np.all(np.isfinite(out.q))
    s = model.at(0.9)
    np.testing.assert_allclose(out.forces_n, s.Yq @ out.q + s.Yv @ out.qdot, rtol=1e-9, atol=1e-6)
