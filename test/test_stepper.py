"""One shaft stepper and one driveline batch run (issue 9): the offline run and the live core.

The references here are the kernels called by hand, with the excitation phase written out as it
was before the stepper existed (offline: p theta + xi of the absolute angle; live: carried from tick
to tick).  Equality is exact: the refactor must not change a bit.
"""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rotor_twin.driveline import DrivelineBatch, DrivelineParams, load_wind_scenario, simulate_driveline
from rotor_twin.driveline.layout import X_THETA, Y_OMEGA, Y_THETA
from rotor_twin.driveline.plant import run_driveline
from rotor_twin.reduction import build_reduced
from rotor_twin.sim.discrete import discretize
from rotor_twin.sim.kernel import locate, shaft_steps
from rotor_twin.sim.shaft import run_shaft
from rotor_twin.sim.stepper import ShaftStepper, excitation_phase
from rotor_twin.sim.transient import simulate
from rotor_twin.twin.core import TwinCore

RPM = np.pi / 30
TWO_PI = 2 * np.pi


@pytest.fixture(scope="module")
def setup(spec):
    _, wind = load_wind_scenario("config/scenarios/paper_ramp.yaml")
    return wind, build_reduced(spec, "static", 8)


def kernel_outputs(disc, x, omega, phase):
    """Bearing forces of a state, as the live core computed them before the stepper."""
    i, t = locate(omega, disc.grid_start_rad_s, disc.grid_step_rad_s, disc.n_grid)
    a = float(disc.model.excitation_amplitude(omega)[0])
    z = np.concatenate([x, [a * np.cos(phase), a * np.sin(phase)]])
    n2 = 2 * disc.n
    ya = disc.W[i, n2:, :] @ z
    return ya if t == 0.0 else (1.0 - t) * ya + t * (disc.W[i + 1, n2:, :] @ z)


def test_simulate_is_the_kernels_along_the_driveline(spec, setup):
    wind, model = setup
    res = simulate(spec, "static", 8, wind, dt_s=1e-3, t_end_s=6.0, model=model, elastic=True, decimate_states=1)
    params = DrivelineParams.from_spec(spec.driveline, wind.filter_time_constant_s)
    t = np.arange(6001) * 1e-3
    out, _ = run_driveline(params.initial_state(0.0, wind.at(0.0), 0.0, 0.0), wind.at(t), 1e-3, params.p,
                           params.tables, np.empty(0), np.empty(0))
    om = np.ascontiguousarray(out[Y_OMEGA])
    disc = discretize(model, 1e-3, om.max(), om.min(), elastic=True)
    (e,) = model.excitation
    ph = np.ascontiguousarray(np.mod(e.pole_multiple * out[Y_THETA] + e.phase_rad, TWO_PI))
    x = np.zeros(2 * disc.n)
    y, q = np.zeros((om.size, disc.m)), np.zeros((om.size, 2 * disc.n))
    mx, mn, ab = np.full(disc.m, -np.inf), np.full(disc.m, np.inf), np.zeros(disc.m)
    shaft_steps(disc.W, disc.grid_start_rad_s, disc.grid_step_rad_s, x, om, ph, model.excitation_amplitude(om), y, q,
                1, 1, mx, mn, ab, 128, disc.band)
    nb2 = model.n_outputs
    np.testing.assert_array_equal(res.omega_rad_s, om)
    np.testing.assert_array_equal(res.forces_n, y[:, :nb2])
    np.testing.assert_array_equal(res.states, q)
    np.testing.assert_array_equal(res.peak_max_n, mx[:nb2])
    np.testing.assert_array_equal(res.elastic_peak_max_n, mx[nb2:])


def test_live_core_follow_is_the_kernel_at_held_speed(setup):
    _, model = setup
    core = TwinCore(model, 5e-4, 20 * RPM)
    disc, p, dt = core.disc, model.excitation[0].pole_multiple, core.dt_s
    x, phase, target = np.zeros(2 * disc.n), 0.0, 0
    for j in range(1, 400):
        w = (2 + 5 * np.sin(j / 40) ** 2) * RPM
        target += 10_000_000 + (j % 7 == 0) * 7_300_000          # late ticks: 20 or 34 steps
        n = core.steps_due(target)
        out = core.advance(target, omega_rad_s=w)
        om = np.full(n, w)
        ph = np.remainder(phase + (p * w * dt) * np.arange(n), TWO_PI)
        peak = np.zeros(disc.m)
        shaft_steps(disc.W, disc.grid_start_rad_s, disc.grid_step_rad_s, x, om, ph, model.excitation_amplitude(om),
                    np.zeros((0, disc.m)), np.zeros((0, 2 * disc.n)), 1, 1, np.full(disc.m, -np.inf),
                    np.full(disc.m, np.inf), peak)
        phase = (phase + p * w * dt * n) % TWO_PI
        forces = kernel_outputs(disc, x, w, phase)
        np.testing.assert_array_equal(out.forces_n, forces)
        np.testing.assert_array_equal(out.peak_abs_n, np.maximum(peak, np.abs(forces)))
        np.testing.assert_array_equal(np.concatenate([out.q, out.qdot]), x)


def test_live_core_plant_is_the_kernels_tick_by_tick(spec, setup):
    wind, model = setup
    core = TwinCore(model, 1e-3, 25.7 * RPM, driveline=spec, mode="plant", initial_speed_rad_s=4 * RPM)
    core.record_steps = True
    disc, p = core.disc, model.excitation[0].pole_multiple
    params = DrivelineParams.from_spec(spec.driveline, 5.0)
    xd = params.initial_state(4 * RPM, 0.0, 0.0, 0.0)
    x, phase = np.zeros(2 * disc.n), 0.0
    for j in range(1, 300):
        v = float(wind.at(j * 0.01))
        torque = 2e6 if 100 < j < 150 else None
        out = core.advance(j * 10_000_000, wind_m_s=v, gen_torque_cmd_n_m=torque)
        g = np.full(10, torque) if torque is not None else np.empty(0)
        res, xd = run_driveline(xd, np.full(10, v), 1e-3, params.p, params.tables, g, np.empty(0))
        theta0 = res[Y_THETA, 0]
        ph = np.remainder(phase + p * (res[Y_THETA] - theta0), TWO_PI)
        om = np.ascontiguousarray(res[Y_OMEGA])
        y = np.zeros((10, disc.m))
        shaft_steps(disc.W, disc.grid_start_rad_s, disc.grid_step_rad_s, x, om, ph, model.excitation_amplitude(om),
                    y, np.zeros((0, 2 * disc.n)), 1, 1, np.full(disc.m, -np.inf), np.full(disc.m, np.inf),
                    np.zeros(disc.m))
        phase = (phase + p * (xd[X_THETA] - theta0)) % TWO_PI
        assert out.omega_rad_s == xd[1]
        np.testing.assert_array_equal(out.step_forces_n, y)
        np.testing.assert_array_equal(out.forces_n, kernel_outputs(disc, x, float(xd[1]), phase))


def test_live_core_starts_at_the_phase_offset(spec):
    """The live twin applies the model's xi as the offline run does (before the stepper it started at 0)."""
    model = build_reduced(replace(spec, excitation=(replace(spec.excitation[0], phase_rad=0.7),)), "static", 4)
    core = TwinCore(model, 1e-3, 10 * RPM)
    w = 6 * RPM
    out = core.advance(200_000_000, omega_rad_s=w)
    k = np.arange(201)
    run = run_shaft(core.disc, np.full(200, w), w * 1e-3 * k[:200])
    np.testing.assert_allclose(np.concatenate([out.q, out.qdot]), run.final_state, rtol=1e-9,
                               atol=1e-12 * np.abs(run.final_state).max())
    assert core.shaft.phase_rad == pytest.approx(float(excitation_phase(200, w * 0.2, 0.7)), abs=1e-9)


def test_stepper_advance_carries_the_phase_over_any_split(setup):
    """Two advances of k and l steps give the bits of one of k + l (the phase is carried, not re-derived)."""
    _, model = setup
    disc = discretize(model, 1e-3, 10 * RPM)
    om = np.linspace(2, 9, 301) * RPM
    theta = np.concatenate([[0.0], np.cumsum(om * 1e-3)])
    one, two = ShaftStepper(disc, 300), ShaftStepper(disc, 300)
    y1, y2 = np.zeros((300, disc.m)), np.zeros((300, disc.m))
    one.advance(om[:300], theta[:300], theta[300], y1)
    two.advance(om[:120], theta[:120], theta[120], y2[:120])
    two.advance(om[120:300], theta[120:300], theta[300], y2[120:])
    np.testing.assert_allclose(y2, y1, rtol=0, atol=1e-9 * np.abs(y1).max())
    assert two.phase_rad == pytest.approx(one.phase_rad, abs=1e-9)
    assert one.outputs(om[-1]) is one.outputs(om[-1])             # one buffer, no allocation per call


def test_driveline_batch_in_chunks_is_one_run(spec, setup):
    wind, _ = setup
    whole = simulate_driveline(spec, wind, 1e-3, 3.0)
    batch = DrivelineBatch(DrivelineParams.from_spec(spec.driveline, wind.filter_time_constant_s), 1e-3)
    batch.reset(0.0, wind.at(0.0), 0.0, 0.0)
    raw = wind.at(np.arange(3001) * 1e-3)
    parts = [batch.run(raw[a:a + 700]) for a in range(0, 3001, 700)]
    for name in ("omega_rad_s", "theta_rad", "pitch_rad", "gen_torque_n_m", "power_w", "wind_filtered_m_s", "flags"):
        np.testing.assert_array_equal(np.concatenate([getattr(r, name) for r in parts]), getattr(whole, name))
    np.testing.assert_array_equal(batch.state[1:], whole.final_state[1:])       # [0]: the time, summed per chunk


def test_twin_does_not_know_the_kernels_array_layout():
    src = Path(__file__).resolve().parent.parent / "rotor_twin" / "twin"
    for f in src.glob("*.py"):
        text = f.read_text()
        assert "driveline.layout" not in text and "driveline.plant" not in text, f.name


@pytest.mark.parametrize("n_state, m", [(40, 16), (80, 16), (408, 16), (1608, 16), (808, 8)])
def test_default_grid_keeps_the_tables_within_budget(n_state, m):
    """The budget counts the real rows: N states + m outputs (16 for 4 bearings with the elastic part)."""
    from rotor_twin.sim.discrete import GRID_STEP_RPM, TABLE_BUDGET_BYTES, default_grid_step
    for span_rpm in (0.5, 5.0, 12.0, 25.7):
        h = default_grid_step(n_state, n_state + m, span_rpm * RPM)
        assert h / (GRID_STEP_RPM * RPM) == pytest.approx(round(h / (GRID_STEP_RPM * RPM)))   # whole multiple
        points = span_rpm * RPM / h + 2
        per_point = 8 * (n_state + m) * (n_state + 2)
        if h > GRID_STEP_RPM * RPM * 1.5:       # coarsened: within budget, up to the two end points
            assert (points - 2) * per_point <= TABLE_BUDGET_BYTES * (1 + 1e-9)
        else:
            assert points * per_point <= TABLE_BUDGET_BYTES


def held_ticks(stepper, speeds, k, ys=None):
    """Advance ``k`` steps per speed with ``advance_held``; every tick's state, outputs and peaks."""
    out = []
    for w in speeds:
        stepper.reset_peaks()
        y = None if ys is None else ys[:k]
        stepper.advance_held(w, k, y)
        out.append((stepper.x.copy(), None if y is None else y.copy(), stepper.peak_max_n.copy(),
                    stepper.peak_min_n.copy(), stepper.peak_abs_n.copy(), stepper.phase_rad,
                    stepper.outputs(w).copy()))
    return out


def test_rest_shortcut_is_bit_for_bit_the_kernel(setup):
    """At speed 0 a proven fixed point is held without the kernel; the results are the kernel's.

    The reference forgets the proof before every tick, so it integrates every step (the last one
    on its own, as the shortcut's proof does; that split is checked against one call below)."""
    _, model = setup
    disc = discretize(model, 5e-4, 2.0, 0.0)
    fast, ref = ShaftStepper(disc, 20), ShaftStepper(disc, 20)
    speeds = [0.0] * 30 + [8.6 * RPM] * 200 + [0.0] * 3000 + [0.5 * RPM] * 50 + [0.0] * 40
    ys_f, ys_r = np.empty((20, disc.m)), np.empty((20, disc.m))
    got, want, held = [], [], []
    for w in speeds:
        held.append(fast.at_rest)
        got += held_ticks(fast, [w], 20, ys_f)
        ref._rest = None
        want += held_ticks(ref, [w], 20, ys_r)
    for g, r in zip(got, want):
        for a, b in zip(g, r):
            np.testing.assert_array_equal(a, b)
    assert ref.rest_steps == 0
    # from rest at 0: held from the second tick on; after spinning, the decay reached the floor
    # (set to zero) and was held from then to the end of the stop (30 s here); never while turning
    assert held[1:31] == [True] * 30 and not any(held[31:231])
    first = 230 + held[230:3230].index(True)
    assert first < 230 + 2000 and all(held[first:3231]) and not any(held[3231:3281])
    assert not any(held[3280:]) and fast.rest_steps == 20 * (29 + 3230 - first)


def test_rest_split_is_one_kernel_call_until_the_floor(setup):
    """The proof takes the last step of a tick on its own: the same bits as one call for the tick."""
    _, model = setup
    disc = discretize(model, 5e-4, 2.0, 0.0)
    live, one = ShaftStepper(disc, 20), ShaftStepper(disc, 20)
    live.advance_held(8.6 * RPM, 20)
    one.advance_held(8.6 * RPM, 20)
    zeros = np.zeros(20)
    for _ in range(300):
        ys = np.empty((20, disc.m))
        live.advance_held(0.0, 20, ys)
        yo = np.empty((20, disc.m))
        one.integrate(zeros, np.full(20, one.phase_rad), yo, amplitude_n=zeros)
        np.testing.assert_array_equal(live.x, one.x)
        np.testing.assert_array_equal(ys, yo)
    assert np.abs(live.x).max() > 1e-20               # still decaying: above the floor, nothing changed


def test_rest_floor_sets_a_decayed_state_to_zero(setup):
    """The free decay cycles among subnormal numbers for ever; below REST_STATE_FLOOR it is zero."""
    from rotor_twin.sim.stepper import REST_STATE_FLOOR
    _, model = setup
    disc = discretize(model, 5e-4, 2.0, 0.0)
    st = ShaftStepper(disc, 20)
    st.advance_held(8.6 * RPM, 20)
    st.x *= 1e-3 * REST_STATE_FLOOR / np.abs(st.x).max()     # a state already far below the floor
    st.advance_held(0.0, 20)
    assert not np.any(st.x) and not st.at_rest            # zero now; proven at the next tick
    st.advance_held(0.0, 20)
    assert st.at_rest
    np.testing.assert_array_equal(st.outputs(0.0), 0.0)
    st.advance_held(1.0 * RPM, 20)                         # any speed ends it
    assert not st.at_rest and np.any(st.x)
