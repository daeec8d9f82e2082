"""The combined driveline: inertia and loss values, integration, brake, external commands, speed,
and the paper's Figure 4 scenario.

Sources: case_study.md (inertias, loss damper, rated values), the paper (Fig. 4 peak 10.9 rpm),
closed forms (exponential decay under the loss damper), and the published model's parameter
script for which torque-rate limit its runs applied.
"""
import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rotor_twin.config import ConfigError, load_model, parse_model, read_yaml
from rotor_twin.driveline import DrivelinePlant, WindSeries, load_wind_scenario, simulate_driveline
from rotor_twin.driveline.brake import brake_torque
from rotor_twin.driveline.filters import lowpass_step
from rotor_twin.driveline.layout import (
    FLAG_BRAKE,
    FLAG_CONSTANT_POWER,
    FLAG_EXTERNAL_PITCH,
    FLAG_EXTERNAL_TORQUE,
    FLAG_HELD,
    FLAG_SHUTDOWN,
)

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "config" / "turbine_10mw.yaml"
RAMP = ROOT / "config" / "scenarios" / "paper_ramp.yaml"
RPM = math.pi / 30.0
W_RATED = 8.3 * 10.7 / 99.0
P_MECH = 10.0e6 / 0.944
T_RATED = P_MECH / W_RATED


@pytest.fixture(scope="module")
def spec():
    return load_model(MODEL).driveline


@pytest.fixture(scope="module")
def ramp():
    return load_wind_scenario(RAMP)[1]


@pytest.fixture(scope="module")
def paper_run(spec, ramp):
    return simulate_driveline(spec, ramp, 1e-3, 100.0)


def with_(spec, rate=None, inertia=None):
    gen = spec.generator if rate is None else dataclasses.replace(spec.generator, torque_rate_limit_n_m_s=rate)
    rotor = spec.rotor_inertia_kg_m2 if inertia is None else inertia - spec.shaft_inertia_kg_m2
    return dataclasses.replace(spec, generator=gen, rotor_inertia_kg_m2=rotor)


# --- model values -----------------------------------------------------------------------------

def test_inertia_is_rotor_block_plus_rigid_shaft(spec):
    assert spec.rotor_inertia_kg_m2 == pytest.approx(7.06e7)
    assert spec.shaft_inertia_kg_m2 == pytest.approx(7.80e7, rel=1e-3)
    assert spec.inertia_kg_m2 == pytest.approx(1.486e8, rel=1e-3)


def test_shaft_inertia_matches_geometry_and_disks():
    """shaft_inertia_kg_m2 = integral of rho pi/32 (Do^4 - Di^4) dz + sum of the disks' Ip."""
    model = load_model(MODEL)
    z = np.linspace(0.0, model.shaft.length_m, 20001)
    do, di = model.shaft.outer_diameter_m(z), model.shaft.inner_diameter_m(z)
    f = model.shaft.material.density_kg_m3 * math.pi / 32.0 * (do ** 4 - di ** 4)
    polar = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(z)))
    assert polar == pytest.approx(2.73e4, rel=0.01)
    total = polar + sum(d.ip_kg_m2 for d in model.disks)
    assert model.driveline.shaft_inertia_kg_m2 == pytest.approx(total, rel=1e-4)


def test_derived_rating_values(spec):
    assert spec.rated_speed_rad_s == pytest.approx(W_RATED, rel=1e-12)
    assert spec.rated_torque_n_m == pytest.approx(T_RATED, rel=1e-12)
    # c = P_mech (1 - eta) / Omega_r^2 = 10.593e6 x 0.056 / 0.89707^2
    assert spec.loss_damping_n_m_s == pytest.approx(P_MECH * 0.056 / W_RATED ** 2, rel=1e-12)
    assert spec.loss_damping_n_m_s == pytest.approx(7.372e5, rel=1e-3)


@pytest.mark.parametrize("path, value, message", [
    (("generator", "torque_rate_limit_n_m_s"), -1.0, "driveline.generator.torque_rate_limit_n_m_s: -1 is outside"),
    (("rating", "efficiency"), 1.2, "driveline.rating.efficiency: 1.2 is outside the allowed range (0, 1]"),
    (("pitch", "max_deg"), 120.0, "driveline.pitch.max_deg: 120 is outside the allowed range [-90, 90]"),
    (("brake", "kinetic_friction"), 0.95, "driveline.brake.kinetic_friction: 0.95 exceeds static_friction"),
    (("generator", "region2_end_rpm"), 9.0, "driveline.generator.region2_end_rpm: 9 is outside the allowed range"),
    (("aero", "radius_m"), 0.0, "driveline.aero.radius_m: 0 is outside the allowed range (0, 500]"),
])
def test_config_errors_name_key_and_range(path, value, message):
    data, _ = read_yaml(MODEL)
    node = data["driveline"]
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ConfigError) as err:
        parse_model(data, source="m.yaml")
    text = str(err.value)
    assert "\n" not in text and text.startswith("m.yaml: ") and message in text


def test_config_rejects_cp_above_betz_and_unknown_keys():
    data, _ = read_yaml(MODEL)
    data["driveline"]["aero"]["cp"][0][9] = 0.61
    with pytest.raises(ConfigError, match=r"driveline\.aero\.cp\[0\]\[9\]: 0\.61 is outside the allowed range"):
        parse_model(data)
    data, _ = read_yaml(MODEL)
    data["driveline"]["pitch"]["rate_limit_deg"] = 8.0
    with pytest.raises(ConfigError, match=r"driveline\.pitch: unknown key\(s\) rate_limit_deg"):
        parse_model(data)


# --- integration and consistency --------------------------------------------------------------

def test_exact_filter_step_is_stable_at_any_step():
    for dt in (1e-4, 1e-3, 0.005, 0.1, 10.0):
        assert lowpass_step(0.0, 1.0, dt, 0.005) == pytest.approx(1.0 - math.exp(-dt / 0.005), rel=1e-12)
        assert 0.0 <= lowpass_step(0.0, 1.0, dt, 0.005) <= 1.0


def test_spin_down_under_the_loss_damper(spec):
    """No wind, no generator torque: J dOmega/dt = -c Omega, Euler: Omega_k = Omega_0 (1 - c dt / J)^k."""
    dt, n, w0 = 0.01, 2000, 1.0
    run = simulate_driveline(spec, WindSeries([0.0], [0.0]), dt, (n - 1) * dt, initial_speed_rad_s=w0,
                             gen_torque_cmd_n_m=0.0)
    a = spec.loss_damping_n_m_s / spec.inertia_kg_m2          # 1/201.6 s
    k = np.arange(n)
    np.testing.assert_allclose(run.omega_rad_s, w0 * (1.0 - a * dt) ** k, rtol=1e-12)
    assert run.omega_rad_s[-1] == pytest.approx(w0 * math.exp(-a * (n - 1) * dt), rel=1e-4)
    # trapezoidal shaft angle against the closed form (w0 / a)(1 - exp(-a t))
    assert run.theta_rad[-1] == pytest.approx(w0 / a * (1.0 - math.exp(-a * (n - 1) * dt)), rel=1e-4)


def test_run_arrays_are_consistent(paper_run, spec, ramp):
    r, dt = paper_run, 1e-3
    assert r.t_s.shape == (100001,) and r.t_s[-1] == pytest.approx(100.0)
    np.testing.assert_allclose(np.diff(r.omega_rad_s), dt * r.omega_dot_rad_s2[:-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.diff(r.theta_rad), 0.5 * dt * (r.omega_rad_s[1:] + r.omega_rad_s[:-1]),
                               rtol=0, atol=1e-12)
    torque_sum = r.aero_torque_n_m - r.gen_torque_n_m - r.loss_torque_n_m - r.brake_torque_n_m
    np.testing.assert_allclose(spec.inertia_kg_m2 * r.omega_dot_rad_s2, torque_sum, rtol=1e-9, atol=1e-3)
    np.testing.assert_allclose(r.loss_torque_n_m, spec.loss_damping_n_m_s * r.omega_rad_s, rtol=1e-12)
    np.testing.assert_allclose(r.power_w, 0.944 * r.gen_torque_n_m * r.omega_rad_s, rtol=1e-12)
    _, raw, filtered = ramp.sample(dt, 100.0)
    np.testing.assert_array_equal(r.wind_m_s, raw)
    np.testing.assert_allclose(r.wind_filtered_m_s, filtered, rtol=0, atol=1e-12)
    assert np.all(np.isfinite(np.stack([r.omega_rad_s, r.aero_torque_n_m, r.cp, r.tip_speed_ratio])))
    assert r.pitch_rad.min() >= 0.0 and r.pitch_rad.max() <= math.pi / 2


def test_live_plant_matches_the_whole_run_kernel(spec, ramp, paper_run):
    plant = DrivelinePlant(spec, wind_filter_time_constant_s=ramp.filter_time_constant_s)
    raw = paper_run.wind_m_s
    for k in range(32000):                         # through start-up, region 2 and into pitch control
        sample = plant.step(raw[k], 1e-3)
        if k % 1000 == 0 or k > 31900:
            assert sample.omega_rad_s == paper_run.omega_rad_s[k]
            assert sample.pitch_rad == paper_run.pitch_rad[k]
            assert sample.gen_torque_n_m == paper_run.gen_torque_n_m[k]
            assert sample.flags == paper_run.flags[k]
    assert plant.omega_rad_s == paper_run.omega_rad_s[32000]
    assert plant.time_s == pytest.approx(32.0)


def test_zero_time_constants_mean_no_filter(spec):
    plant = DrivelinePlant(spec, wind_filter_time_constant_s=0.0)
    assert plant.step(12.0, 0.01).wind_filtered_m_s == 12.0        # the current wind, not the previous
    assert plant.step(13.0, 0.01).wind_filtered_m_s == 13.0
    fast = dataclasses.replace(spec, generator=dataclasses.replace(spec.generator, speed_filter_time_constant_s=0.0))
    plant = DrivelinePlant(fast)
    plant.reset(initial_speed_rad_s=0.5, initial_wind_m_s=9.0)
    plant.step(9.0, 0.01)
    s = plant.step(9.0, 0.01)
    assert s.omega_filtered_rad_s == s.omega_rad_s


def test_external_commands_replace_the_controllers(spec):
    plant = DrivelinePlant(spec)
    plant.reset(initial_speed_rad_s=W_RATED, initial_wind_m_s=14.0, initial_pitch_rad=0.1)
    s = plant.step(14.0, 0.01, gen_torque_cmd_n_m=3.0e6, pitch_cmd_rad=0.2)
    assert s.gen_torque_n_m == 3.0e6 and s.pitch_rad == 0.2
    assert s.flags & FLAG_EXTERNAL_TORQUE and s.flags & FLAG_EXTERNAL_PITCH
    s = plant.step(14.0, 0.01)                    # internal again, starting from the applied values
    assert not s.flags & (FLAG_EXTERNAL_TORQUE | FLAG_EXTERNAL_PITCH)
    assert abs(s.pitch_rad - 0.2) <= 8.0 * math.pi / 180.0 * 0.01 + 1e-15       # rate-limited from 0.2 rad
    assert abs(s.gen_torque_n_m - 3.0e6) <= spec.generator.torque_rate_limit_n_m_s * 0.01 + 1e-6
    # array commands in a whole run: torque held at zero, pitch follows the command
    wind = WindSeries([0.0, 10.0], [12.0, 12.0])
    cmd = np.linspace(0.0, 0.3, 1001)
    run = simulate_driveline(spec, wind, 0.01, 10.0, gen_torque_cmd_n_m=0.0, pitch_cmd_rad=cmd)
    assert np.all(run.gen_torque_n_m == 0.0)
    np.testing.assert_array_equal(run.pitch_rad, cmd)
    with pytest.raises(ValueError, match="pitch_cmd_rad: expected a number or 1001 values"):
        simulate_driveline(spec, wind, 0.01, 10.0, pitch_cmd_rad=cmd[:-1])


# --- brake ------------------------------------------------------------------------------------

def test_brake_friction_law(spec):
    j, dt = spec.inertia_kg_m2, 0.01
    static, kinetic = spec.brake.static_torque_n_m, spec.brake.kinetic_torque_n_m
    assert static == pytest.approx(0.9 * 2 * 5.0 * 1.0e7) and kinetic == pytest.approx(0.7 * 2 * 5.0 * 1.0e7)
    assert brake_torque(0.5, 1e6, j, dt, False, static, kinetic) == (0.0, False)
    assert brake_torque(0.0, 5.0e7, j, dt, True, static, kinetic) == (5.0e7, True)         # held (static)
    assert brake_torque(0.0, 8.0e7, j, dt, True, static, kinetic) == (8.0e7, True)         # 8e7 < 9e7
    assert brake_torque(0.0, 1.0e8, j, dt, True, static, kinetic) == (kinetic, False)      # breaks away
    assert brake_torque(0.5, 0.0, j, dt, True, static, kinetic) == (kinetic, False)        # sliding
    assert brake_torque(-0.5, 0.0, j, dt, True, static, kinetic) == (-kinetic, False)
    w = 1e-4                                                                                # stops this step
    torque, held = brake_torque(w, 1.0e6, j, dt, True, static, kinetic)
    assert held and torque == pytest.approx(1.0e6 + j * w / dt)


@pytest.mark.parametrize("dt", [1e-3, 0.05])
def test_cut_out_brakes_the_rotor_to_standstill_without_chatter(spec, dt):
    wind = WindSeries([0.0], [27.0])                    # steady 27 m/s, above cut-out
    run = simulate_driveline(spec, wind, dt, 60.0, initial_speed_rad_s=W_RATED, initial_pitch_rad=0.3)
    assert np.all(run.flags & FLAG_SHUTDOWN) and np.all(run.flags & FLAG_BRAKE)
    assert np.all(run.gen_torque_n_m == 0.0)
    stop = int(np.argmax(run.omega_rad_s == 0.0))
    assert stop > 0 and run.t_s[stop] < 30.0
    assert np.all(run.omega_rad_s[stop:] == 0.0)               # stays exactly at rest
    assert np.all(run.flags[stop:] & FLAG_HELD)
    assert np.all(np.diff(run.omega_rad_s[:stop]) < 0.0)       # monotonic deceleration, no sign flips
    held = slice(stop + 1, None)
    assert np.all(np.abs(run.brake_torque_n_m[held]) <= spec.brake.static_torque_n_m)
    assert run.pitch_deg[-1] == pytest.approx(90.0)


# --- the paper's Figure 4 scenario ------------------------------------------------------------

def test_default_peak_speed(paper_run):
    """The default reproduces the published model (J = 1.486e8, torque rate 6.475e5 N m/s).

    The paper reports a 10.9 rpm peak; the case study's independent reconstruction of the published
    model gives 11.3-11.4 rpm with its slow (mis-converted) torque ramp.  The default therefore peaks
    above the paper's 10.9 +- 0.3 band, near the reconstruction: this test asserts that, not the
    paper's number.
    """
    peak = paper_run.speed_rpm.max()
    assert 11.2 < peak < 11.45
    assert 30.0 < paper_run.t_s[np.argmax(paper_run.speed_rpm)] < 40.0


def test_intended_torque_rate_peaks_as_the_paper(spec, ramp):
    """With the intended +-5 T_rated/s limit the peak is the paper's 10.9 +- 0.3 rpm (case study: ~10.8)."""
    run = simulate_driveline(with_(spec, rate=5.0 * T_RATED), ramp, 1e-3, 100.0)
    peak = run.speed_rpm.max()
    assert abs(peak - 10.9) <= 0.3
    assert abs(peak - 10.8) <= 0.1


def test_figure4_shape(paper_run):
    r = paper_run
    hold = (r.t_s >= 50.0) & (r.t_s <= 65.0)              # 20 m/s, pitch control, constant power
    assert np.all(r.flags[hold] & FLAG_CONSTANT_POWER)
    np.testing.assert_allclose(r.power_w[hold], 10.0e6, rtol=1e-3)
    assert r.speed_rpm[hold].max() < r.speed_rpm.max() - 1.0    # settles well below the peak
    assert r.pitch_deg[r.t_s < 25.0].max() == 0.0                # no pitch while accelerating
    assert r.pitch_deg[hold].min() > 10.0
    assert r.pitch_deg[-1] == 0.0 and r.speed_rpm[-1] < 4.91    # calm: below cut-in, no pitch


def test_paper_run_uses_the_compiled_kernel(spec, ramp):
    """With numba installed the driveline runs compiled (its speed is measured by `rotor-twin
    bench-kernel`, not asserted here): the kernel's dispatcher holds a compiled signature."""
    from rotor_twin._jit import HAVE_NUMBA
    from rotor_twin.driveline import plant
    simulate_driveline(spec, ramp, 1e-3, 100.0)
    assert HAVE_NUMBA and plant.run_driveline_rows.signatures, "numba missing or the kernel not compiled"


def test_compiled_kernel_matches_pure_python(spec, ramp, tmp_path):
    """The numba kernels and the plain-Python fallback agree (also catches a stale numba cache)."""
    code = ("import json, sys; from rotor_twin.config import load_model; "
            "from rotor_twin.driveline import load_wind_scenario, simulate_driveline; "
            f"r = simulate_driveline(load_model({str(MODEL)!r}), load_wind_scenario({str(RAMP)!r})[1], 0.01, 45.0); "
            "json.dump([r.omega_rad_s.tolist(), r.pitch_rad.tolist(), r.gen_torque_n_m.tolist()], sys.stdout)")
    env = dict(os.environ, ROTOR_TWIN_NO_JIT="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300,
                         cwd=ROOT, check=True).stdout
    omega, pitch, torque = (np.array(a) for a in json.loads(out))
    r = simulate_driveline(spec, ramp, 0.01, 45.0)
    np.testing.assert_allclose(r.omega_rad_s, omega, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r.pitch_rad, pitch, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r.gen_torque_n_m, torque, rtol=1e-12, atol=1e-6)
