"""``rotor-twin estimate MODEL --measurements BAG`` end to end (issue 17, item 7).

The measurements are a truth run of the lumped-mass 200-DOF model (sim/measure.py, the code of
``simulate --sensors``) held at 8.6 rpm for 10 s with its excitation x 1.3 and + 45 deg from t = 0,
accelerometers x and y at bearings 2 and 3 (config/sensors_bearings_2_3.yaml, 1e-4 m/s^2 RMS); the
twin is cm 40 (the model file's default tables), a different model.  What must hold:

- the identified amplitude and phase within the issue's targets (2 %, 2 deg), which is where the
  reduction's own bias lies (measured 1.1 % and 0.15 deg at 10 s; the filter's reported stds, 0.09 %
  and 0.05 deg, cover the noise only, so they bound the injected change's visibility, not the bias);
- every bearing force's NRMSE at least 20x better than the open-loop twin's (the nominal model on
  the same speed, 71 % off because the excitation is 30 % and 45 deg off), and within the issue's
  3 % at the sensed bearings 2 and 3;
- a bag rewritten by ``rosbags`` (sqlite3, wall-clock stamps) gives the same estimates bit for bit;
- bad input: one line ``rotor-twin: error: <key>: ...``, exit status 2.
"""
import dataclasses
import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import CONFIG, MODEL, ROOT

from rotor_twin.cli import main
from rotor_twin.cli_measure import load_sensors
from rotor_twin.config.faults import FaultSpec
from rotor_twin.sim.measure import measure
from rotor_twin.sim.measure_bag import MeasureBag

SENSORS = CONFIG / "sensors_bearings_2_3.yaml"
DT = 5e-4
T_END = 10.0
WALL_NS = 1_700_000_000_123_456_789


@pytest.fixture(scope="module")
def bag(spec, tmp_path_factory):
    """10 s at 8.6 rpm, excitation x 1.3 and + 45 deg from t = 0, lumped mass 200 DOF (about 12 s)."""
    path = tmp_path_factory.mktemp("estimate") / "run.mcap"
    sensors = load_sensors(str(SENSORS), spec)
    k = int(round(T_END / DT)) + 1
    w = 8.6 * np.pi / 30
    t = np.arange(k) * DT
    dl = SimpleNamespace(t_s=t, omega_rad_s=np.full(k, w), theta_rad=w * t)
    faults = (FaultSpec("excitation_amplitude", "excitation", 0.0, factor=1.3),
              FaultSpec("excitation_phase", "excitation", 0.0, offset_rad=np.pi / 4))
    writer = MeasureBag(str(path), sensors, [b.name for b in spec.bearings], [e.name for e in spec.excitation])
    try:
        # the truth's tables on a 0.05 rpm grid, of which 8.6 rpm is a point: the exact lumped model at this speed (on
        # the default 0.25 rpm grid the kernel blends the 8.5 and 8.75 rpm tables, a 1 % error of the truth's own)
        measure(spec, "lumped", 200, dl, sensors, writer, noise_seed=3, faults=faults, decimate=4,
                grid_step_rad_s=0.05 * np.pi / 30)
    finally:
        writer.close()
    return path


def estimate(bag_path, out, *extra):
    cmd = [sys.executable, "-m", "rotor_twin", "estimate", str(MODEL), "--measurements", str(bag_path),
           "--sensors", str(SENSORS), "--out", str(out), "--json", *extra]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def test_estimate_identifies_the_changed_excitation_and_beats_the_open_loop(bag, tmp_path):
    out = tmp_path / "est.npz"
    s = estimate(bag, out, "--method", "cm", "--dof", "40", "--score-from-s", "5")
    src = s["truth"]["sources"]["excitation"]
    assert src["amplitude_true_n"] == pytest.approx(1.3 * 20000.0, rel=1e-12)          # the injected truth
    assert abs(np.degrees(src["phase_true_rad"]) - 45.0) < 1e-6
    assert abs(src["amplitude_error"]) < 0.02, src
    assert abs(np.degrees(src["phase_error_rad"])) < 2.0, src
    # the reported stds: far below the injected change (30 %, 45 deg), so the identification can tell it
    assert 0 < src["amplitude_std_rel"] < 0.01 and 0 < np.degrees(src["phase_std_rad"]) < 1.0, src
    nr = s["truth"]["nrmse"]
    for label, d in nr.items():
        assert d["open_loop"] > 0.5, (label, d)
        assert d["estimate"] < d["open_loop"] / 20, (label, d)
    for b in ("bearing_2", "bearing_3"):
        assert nr[f"{b}.fx"]["estimate"] < 0.03 and nr[f"{b}.fy"]["estimate"] < 0.03, nr
    data = np.load(out)
    # consistency once settled: the first second (x = 0 and the nominal excitation against a truth 30 % and 45 deg
    # off) is a start-up transient with NIS up to 10, which the whole run's mean (s["mean_nis"]) carries
    settled = np.nanmean(data["nis"][data["t_s"] >= 5.0])
    assert abs(settled / 4 - 1) < 0.1, (settled, s["mean_nis"])
    n = int(round(T_END / DT)) + 1
    assert s["steps"] == n and data["t_s"].shape == (n,) and data["t_s"][0] == 0.0
    assert data["t_s"][-1] == pytest.approx(T_END, abs=1e-12)
    np.testing.assert_allclose(data["omega_rad_s"], 8.6 * np.pi / 30, rtol=1e-12)
    # the twin's shaft angle (the speed held over each step, kept modulo 2 pi) of the constant speed
    off = np.angle(np.exp(1j * (data["theta_rad"] - 8.6 * np.pi / 30 * data["t_s"])))
    assert np.all(np.abs(off) < 1e-9) and np.all((0 <= data["theta_rad"]) & (data["theta_rad"] < 2 * np.pi))
    assert data["excitation.amplitude_n"][-1] == src["amplitude_n"]
    assert np.all(data["bearing_3.fx_std_n"] > 0) and np.all(np.isfinite(data["nis"]))


def _rewrite_with_rosbags(src, dst, offset_ns):
    """Copy every message of ``src`` into a rosbags-written sqlite3 bag, every stamp moved by ``offset_ns``."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from rotor_twin.replay import BagReader

    def moved(stamp):
        ns = stamp.sec * 1_000_000_000 + stamp.nanosec + offset_ns
        return dataclasses.replace(stamp, sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    with BagReader(src) as reader, Writer(dst, version=8, storage_plugin=StoragePlugin.SQLITE3) as w:
        store = reader.typestore()
        conns = {t: w.add_connection(t, ty, typestore=store) for t, ty in reader.topics().items()}
        types = reader.topics()
        for m in reader.raw_messages():
            data = m.data
            if types[m.topic] != "std_msgs/msg/Float64":
                msg = store.deserialize_cdr(m.data, types[m.topic])
                msg = dataclasses.replace(msg, header=dataclasses.replace(msg.header, stamp=moved(msg.header.stamp)))
                data = bytes(store.serialize_cdr(msg, types[m.topic]))
            w.write(conns[m.topic], m.log_time_ns + offset_ns, data)


def test_a_rosbags_bag_with_wall_clock_stamps_is_estimated_like_ours(bag, tmp_path):
    foreign = tmp_path / "foreign"
    _rewrite_with_rosbags(bag, foreign, WALL_NS)
    assert (foreign / "foreign.db3").is_file()
    ours = estimate(bag, tmp_path / "ours.npz", "--method", "sde", "--dof", "20")
    theirs = estimate(foreign, tmp_path / "theirs.npz", "--method", "sde", "--dof", "20")
    ours.pop("out"), theirs.pop("out")
    assert theirs == ours
    a, b = np.load(tmp_path / "ours.npz"), np.load(tmp_path / "theirs.npz")
    assert sorted(a.files) == sorted(b.files)
    for key in a.files:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def _error(capsys, *argv):
    try:
        code = main(["estimate", str(MODEL), *argv])
    except SystemExit as exc:                 # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("rotor-twin: error: "), err
    return err


def test_bad_input_is_one_line_naming_the_key(bag, tmp_path, capsys):
    s = ["--sensors", str(SENSORS)]
    assert "error: --measurements: bag not found" in _error(capsys, "--measurements", str(tmp_path / "no.mcap"), *s)
    assert "error: --sensors: " in _error(capsys, "--measurements", str(bag))      # the model file has none
    other = tmp_path / "other.yaml"
    other.write_text("sensors:\n  - {name: b9, z_m: 5.0, axis: x, quantity: acceleration, noise_std: 1.0e-4, "
                     "sample_rate_hz: 2000.0}\n")
    err = _error(capsys, "--measurements", str(bag), "--sensors", str(other))
    assert "error: --measurements: " in err and "has no /sensors/b9 for sensor 'b9'" in err
    rates = tmp_path / "rates.yaml"
    rates.write_text(SENSORS.read_text().replace("sample_rate_hz: 2000.0}", "sample_rate_hz: 1000.0}", 1))
    assert "error: --sensors: the estimator steps once per sample" in _error(
        capsys, "--measurements", str(bag), "--sensors", str(rates))
    assert "error: --out: " in _error(capsys, "--measurements", str(bag), *s, "--out", str(tmp_path / "e.txt"))
    assert "error: --settle-s: " in _error(capsys, "--measurements", str(bag), *s, "--settle-s", "-1")
    assert "error: --gate-sigma: " in _error(capsys, "--measurements", str(bag), *s, "--gate-sigma", "0")
    assert "error: --score-from-s: 50 s is after the last sample" in _error(
        capsys, "--measurements", str(bag), *s, "--score-from-s", "50")
    assert "error: --method: " in _error(capsys, "--measurements", str(bag), *s, "--method", "nope")
    from rotor_twin.replay import BagWriter
    from rotor_twin.replay.types import FLOAT64
    wind = tmp_path / "wind.mcap"
    with BagWriter(str(wind)) as w:
        w.write("/wind_speed", FLOAT64, {"data": 8.0}, 0)
    assert "error: --measurements: " in _error(capsys, "--measurements", str(wind), *s)
    assert "has no /shaft_speed topic" in _error(capsys, "--measurements", str(wind), *s)
