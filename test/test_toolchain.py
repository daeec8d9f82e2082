"""rotor_twin.toolchain: OpenFAST outputs and TurbSim files read through openfast-io (issue 20, item 1).

The OpenFAST files are written here in the formats OpenFAST documents (test/openfast_files.py:
FAST_InitOutput's text header, WrBinFAST's binary layout with each FileFmtID), because no library
here writes them; the TurbSim files by openfast-io's own writer.  Each is read by openfast-io's
reader and by our adapter, which must agree (units converted with factors written out here:
pi/30 rad/s per rpm, pi/180 rad per deg, 1000 N m per kN m).
"""
import math

import numpy as np
import pytest
from openfast_files import example_channels, write_binary_outb, write_bts, write_text_out
from openfast_io.FAST_output_reader import load_ascii_output, load_binary_output
from openfast_io.turbsim_file import TurbSimFile

from rotor_twin.config import ConfigError
from rotor_twin.replay import read_float64_series
from rotor_twin.sim.follow import HeldSpeed, follow_chunks
from rotor_twin.sim.io import load_run_inputs, load_wind_source
from rotor_twin.toolchain import read_toolchain_file
from rotor_twin.toolchain.bag import write_bag

FACTOR = {"RotSpeed": math.pi / 30.0, "Wind1VelX": 1.0, "GenTq": 1000.0, "BldPitch1": math.pi / 180.0}
FIELD = {"RotSpeed": "shaft_speed_rad_s", "Wind1VelX": "wind_m_s", "GenTq": "gen_torque_n_m", "BldPitch1": "pitch_rad"}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("openfast")
    names, units, cols = example_channels()
    out = {"text": d / "run.out"}
    write_text_out(out["text"], names, units, cols)
    for fid in (1, 2, 3, 4):
        out[fid] = d / f"run_{fid}.outb"
        write_binary_outb(out[fid], names, units, cols, file_id=fid)
    return out, names, cols


@pytest.mark.parametrize("which", ["text", 1, 2, 3, 4])
def test_openfast_outputs_read_alike_by_openfast_io_and_the_adapter(files, which):
    paths, names, cols = files
    path = paths[which]
    if which == "text":
        data, info = load_ascii_output(str(path))
    else:
        data, info, _ = load_binary_output(str(path))
    assert info["attribute_names"] == names
    series = read_toolchain_file(path)
    assert series.kind == ("openfast-text" if which == "text" else "openfast-binary")
    np.testing.assert_array_equal(series.times_ns, np.round((data[:, 0] - data[0, 0]) * 1e9).astype(np.int64))
    for j, name in enumerate(names[1:], start=1):
        ours = getattr(series, FIELD[name])
        np.testing.assert_allclose(ours, data[:, j] * FACTOR[name], rtol=1e-12, atol=0.0)
        # and both are the values written, to the file's resolution: 3 decimals in text (ES10.3E2),
        # half a step of the 16-bit compression ((max - min) / 65535) in binary, exact uncompressed
        true = np.asarray(cols[j])
        if which == "text":
            tol = 5e-4 * np.abs(true) + 1e-12
        elif which == 3:
            tol = 1e-12 * (1 + np.abs(true))
        else:
            tol = 0.51 * (true.max() - true.min()) / 65535 + 1e-6 * np.abs(true)
        assert np.all(np.abs(data[:, j] - true) <= tol), name


def test_text_and_binary_outputs_give_the_same_series(files):
    paths, _, _ = files
    a, b = read_toolchain_file(paths["text"]), read_toolchain_file(paths[2])
    np.testing.assert_array_equal(a.times_ns, b.times_ns)
    np.testing.assert_allclose(a.shaft_speed_rad_s, b.shaft_speed_rad_s, atol=1e-3 * a.shaft_speed_rad_s.max())
    assert a.description.startswith("Description from the FAST input file") and "rotor_twin test run" in b.description


def _write(path, names, units, cols, binary=False):
    (write_binary_outb if binary else write_text_out)(path, names, units, cols)
    return path


@pytest.mark.parametrize("case,expect", [
    ("no_speed_no_wind", "has neither a RotSpeed nor a Wind1VelX channel"),
    ("time_backwards", "time is not increasing: row 4"),
    ("bad_unit", "channel RotSpeed is in (deg/s); expected one of (rpm), (rad/s)"),
    ("negative_speed", "channel RotSpeed: 1 rows outside the allowed range, which is >= 0 rpm (row 6: -0.5 rpm)"),
    ("wind_too_high", "channel Wind1VelX: 1 rows outside the allowed range, which is in [0, 80] m/s"),
    ("truncated", "truncated, or not an OpenFAST binary output"),
    ("bad_file_id", "its FileFmtID is 9"),
    ("not_numbers", "not an OpenFAST text output"),
    ("missing", "file not found"),
])
def test_a_bad_openfast_file_is_one_line_naming_the_file_and_what_is_wrong(tmp_path, case, expect):
    names, units, cols = example_channels(duration_s=1.0, dt_s=0.1)
    cols = [np.array(c, dtype=float) for c in cols]
    path = tmp_path / f"{case}.out"
    if case == "no_speed_no_wind":
        _write(path, ["Time", "GenTq"], ["(s)", "(kN-m)"], [cols[0], cols[3]])
    elif case == "time_backwards":
        cols[0][3] = cols[0][1]
        _write(path, names, units, cols)
    elif case == "bad_unit":
        _write(path, names, ["(s)", "(m/s)", "(deg/s)", "(kN-m)", "(deg)"], cols)
    elif case == "negative_speed":
        cols[2][5] = -0.5
        _write(path, names, units, cols)
    elif case == "wind_too_high":
        cols[1][2] = 95.0
        _write(path, names, units, cols)
    elif case == "truncated":
        path = _write(tmp_path / "t.outb", names, units, cols, binary=True)
        path.write_bytes(path.read_bytes()[:-7])
    elif case == "bad_file_id":
        path = _write(tmp_path / "id.outb", names, units, cols, binary=True)
        path.write_bytes(b"\x09\x00" + path.read_bytes()[2:])
    elif case == "not_numbers":
        _write(path, names, units, cols)
        path.write_text(path.read_text().replace("0.000E+00", "n/a", 1))
    with pytest.raises(ConfigError) as err:
        read_toolchain_file(path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(path)) and expect in msg, msg


def test_follow_needs_rotspeed_and_plant_needs_wind1velx(tmp_path):
    _, _, cols = example_channels(duration_s=1.0, dt_s=0.1)
    only_wind = _write(tmp_path / "wind.out", ["Time", "Wind1VelX"], ["(s)", "(m/s)"], [cols[0], cols[1]])
    only_speed = _write(tmp_path / "speed.outb", ["Time", "RotSpeed"], ["(s)", "(rpm)"], [cols[0], cols[2]], True)
    with pytest.raises(ConfigError, match=r"wind.out: has no RotSpeed channel, which --drive follow needs"):
        load_run_inputs(only_wind, drive="follow")
    with pytest.raises(ConfigError, match=r"speed.outb: has no Wind1VelX channel, which plant mode needs"):
        load_run_inputs(only_speed, drive="plant")
    assert load_run_inputs(only_wind).mode == "plant" and load_run_inputs(only_speed).mode == "follow"


# -- TurbSim ---------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def bts(tmp_path_factory):
    d = tmp_path_factory.mktemp("turbsim")
    odd, even = d / "odd.bts", d / "even.bts"
    write_bts(odd, duration_s=4.0, ny=5, nz=5)          # the hub on the grid
    write_bts(even, duration_s=4.0, ny=4, nz=6, seed=5)  # the hub between grid points
    return odd, even


def test_turbsim_hub_wind_is_openfast_io_s_hub_point(bts):
    odd, _ = bts
    ts = TurbSimFile(str(odd))
    u, _, _ = ts.valuesAt(0.0, float(ts["zRef"]))        # nearest point: the hub itself on an odd grid
    series = read_toolchain_file(odd, "hub")
    np.testing.assert_allclose(series.wind_m_s, u, rtol=1e-12)
    np.testing.assert_array_equal(series.times_ns, np.round(ts["t"] * 1e9).astype(np.int64))


def test_turbsim_hub_wind_between_grid_points_is_bilinear(bts):
    from scipy.interpolate import RegularGridInterpolator
    _, even = bts
    ts = TurbSimFile(str(even))
    ref = [RegularGridInterpolator((ts["y"], ts["z"]), ts["u"][0, k])([0.0, float(ts["zRef"])])[0]
           for k in range(ts["u"].shape[1])]
    np.testing.assert_allclose(read_toolchain_file(even, "hub").wind_m_s, ref, rtol=1e-12)


def test_turbsim_rotor_wind_is_the_mean_over_the_disk(bts):
    odd, _ = bts
    ts = TurbSimFile(str(odd))
    radius, z_hub = 99.0, float(ts["zRef"])
    points = [(i, j) for i, y in enumerate(ts["y"]) for j, z in enumerate(ts["z"])
              if math.hypot(y, z - z_hub) <= radius]
    assert 1 < len(points) < ts["y"].size * ts["z"].size
    ref = np.mean([ts["u"][0, :, i, j] for i, j in points], axis=0)
    np.testing.assert_allclose(read_toolchain_file(odd, "rotor", radius).wind_m_s, ref, rtol=1e-12)
    with pytest.raises(ConfigError, match=r"odd.bts: the rotor disk \(radius 150 m .*does not fit the grid"):
        read_toolchain_file(odd, "rotor", 150.0)


def test_a_bad_turbsim_file_is_one_line(tmp_path, bts):
    odd, _ = bts
    bad = tmp_path / "short.bts"
    bad.write_bytes(odd.read_bytes()[:40])
    with pytest.raises(ConfigError, match=r"short.bts: truncated, or not a TurbSim binary file"):
        read_toolchain_file(bad)


# -- the bag and follow mode ------------------------------------------------------------------------------

def test_the_bag_holds_the_series_in_si_and_simulate_reads_it_alike(tmp_path, files, bts):
    paths, _, _ = files
    series = read_toolchain_file(paths[4])
    counts = write_bag(series, tmp_path / "run")
    assert counts == {t: series.times_ns.size for t in ("/shaft_speed", "/wind_speed", "/generator_torque_cmd",
                                                       "/pitch_cmd")}
    for topic, field in (("/shaft_speed", "shaft_speed_rad_s"), ("/wind_speed", "wind_m_s"),
                         ("/generator_torque_cmd", "gen_torque_n_m"), ("/pitch_cmd", "pitch_rad")):
        t, v = read_float64_series(tmp_path / "run", topic)
        np.testing.assert_array_equal(v, getattr(series, field))
        np.testing.assert_allclose(t, series.times_s, atol=1e-12)
    write_bag(read_toolchain_file(bts[0]), tmp_path / "wind.mcap")
    a, _ = load_wind_source(bts[0])
    b, _ = load_wind_source(tmp_path / "wind.mcap")
    np.testing.assert_array_equal(a.wind_m_s, b.wind_m_s)
    np.testing.assert_allclose(a.times_s, b.times_s, atol=1e-12)


def _twin_follow_steps(times_ns, speed, dt_ns, n):
    """twin_node's follow mode step by step: a sample at t_i is taken when the twin has integrated up to
    (t_i // dt) steps and is held from there (twin/loop.py, twin/core.py), the angle summed per step."""
    om, th, held, theta, k = np.zeros(n), np.zeros(n), 0.0, 0.0, 0
    for t_i, w in zip(list(times_ns) + [None], list(speed) + [None]):
        upto = n if t_i is None else min(t_i // dt_ns, n)
        while k < upto:
            om[k], th[k] = held, theta
            theta += held * dt_ns * 1e-9
            k += 1
        held = w
    return om, th


def test_held_speed_steps_as_twin_node_s_follow_mode():
    times_ns = np.array([0, 12_500_000, 25_000_000, 37_500_000, 50_000_000, 90_000_000])
    speed = np.array([0.1, 0.3, 0.2, 0.5, 0.4, 0.6])
    dt_s, n = 1e-3, 120
    om_ref, th_ref = _twin_follow_steps(times_ns, speed, 1_000_000, n)
    held = HeldSpeed(times_ns, speed)
    for length in (n, 7):                                # one chunk, or many: the same
        om = np.concatenate([c.omega_rad_s for _, _, c in follow_chunks(held, dt_s, 0.0, n, length)])
        th = np.concatenate([c.theta_rad for _, _, c in follow_chunks(held, dt_s, 0.0, n, length)])
        np.testing.assert_array_equal(om, om_ref)
        np.testing.assert_allclose(th, th_ref, rtol=1e-12, atol=1e-15)


def test_follow_mode_at_a_constant_recorded_speed_reaches_the_frequency_domain_steady_state(tmp_path):
    """An OpenFAST RotSpeed held at 8 rpm: the last two revolutions of simulate's follow-mode forces, fitted
    onto cos/sin of each source's order p theta, have the amplitudes of analysis.harmonic_response (the
    state-space solve at that speed): measured 6e-12 relative (2026-12-24); test 1e-8."""
    from rotor_twin.analysis import harmonic_response
    from rotor_twin.config import load_model
    from rotor_twin.reduction import build_reduced
    from rotor_twin.resources import config_path
    from rotor_twin.sim.transient import simulate
    rpm, dt_s = 8.0, 1e-3
    t = np.arange(0, 20.001, 0.05)
    path = tmp_path / "const.outb"
    write_binary_outb(path, ["Time", "RotSpeed"], ["(s)", "(rpm)"], [t, np.full(t.size, rpm)], file_id=3)
    spec = load_model(config_path("turbine_10mw.yaml"))
    model = build_reduced(spec, "sde", 12)
    inputs = load_run_inputs(path)
    res = simulate(spec, "sde", 12, None, dt_s=dt_s, speed=inputs.speed, elastic=False, model=model)
    w = rpm * math.pi / 30.0
    ref = harmonic_response(model, [w])
    n = 2 * int(round(2 * math.pi / w / dt_s))
    theta, y = res.theta_rad[-n:], res.forces_n[-n:]
    basis = np.column_stack([f(p * theta) for p in ref.orders for f in (np.cos, np.sin)])
    coef = np.linalg.lstsq(basis, y, rcond=None)[0]
    amp = np.hypot(coef[0::2], coef[1::2])                    # (orders, outputs)
    np.testing.assert_allclose(amp, np.abs(ref.phasors_n[0]), rtol=1e-8)
