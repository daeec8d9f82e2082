"""Measurements with a known truth (issue 17, item 3): sample times and counts, noise statistics,
faults, and the bag read back by third-party readers (rosbags' AnyReader, mcap_ros2's decoder).

The truth is the lumped-mass model (10 elements here, to keep the test short; the CLI test runs the
default 200-DOF model).  Noise bounds: the sample mean of n draws of N(0, s^2) lies within
5 s / sqrt(n) (a 5-sigma bound) and the sample standard deviation within 5 s / sqrt(2 n) of s.
"""
import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import MODEL, ROOT

from rotor_twin.config import ConfigError, SensorSpec
from rotor_twin.config.faults import FaultSpec
from rotor_twin.sim.measure import measure
from rotor_twin.sim.measure_bag import MeasureBag

RPM = np.pi / 30
DT = 5e-4
SENSORS = (SensorSpec("b2_ax", 5.0, "x", "acceleration", 1e-4, 2000.0),
           SensorSpec("b3_ay", 8.0, "y", "acceleration", 2e-4, 2000.0),
           SensorSpec("b2_dx", 5.0, "x", "displacement", 1e-9, 500.0))


def held(speed_rpm, t_end_s, dt=DT):
    k = int(round(t_end_s / dt)) + 1
    t = np.arange(k) * dt
    w = speed_rpm * RPM
    return SimpleNamespace(t_s=t, omega_rad_s=np.full(k, w), theta_rad=w * t)


class Keep:
    def __init__(self):
        self.chunks = []

    def __call__(self, chunk):
        self.chunks.append(chunk)

    def cat(self):
        c = self.chunks
        samples = [tuple(np.concatenate([ch.samples[s][j] for ch in c]) for j in range(3)) for s in range(len(SENSORS))]
        return (np.concatenate([ch.t_ns for ch in c]), np.concatenate([ch.forces_n for ch in c]),
                np.concatenate([ch.excitation_n for ch in c]), samples)


@pytest.fixture(scope="module")
def healthy(spec):
    keep = Keep()
    info = measure(spec, "lumped", 40, held(8.6, 30.0), SENSORS, keep, noise_seed=7, decimate=4)
    return info, keep.cat()


def test_sample_times_and_counts_are_exact(healthy):
    info, (t_ns, forces, exc, samples) = healthy
    assert info["steps"] == 60001 and info["dt_ns"] == 500_000
    for s, (sen, (ts, _, _)) in enumerate(zip(SENSORS, samples)):
        period_ns = int(round(1e9 / sen.sample_rate_hz))
        n = (60001 - 1) // int(round(1 / (sen.sample_rate_hz * DT))) + 1
        assert len(ts) == n == info["samples"][s]
        np.testing.assert_array_equal(ts, np.arange(n, dtype=np.int64) * period_ns)
    np.testing.assert_array_equal(t_ns, np.arange(0, 60001, 4, dtype=np.int64) * 500_000)
    assert forces.shape == (len(t_ns), 8) and exc.shape == (len(t_ns), 2)


def test_noise_statistics_within_their_sampling_bounds(healthy):
    _, (_, _, _, samples) = healthy
    for sen, (_, v, truth) in zip(SENSORS, samples):
        e = v - truth
        n = len(e)
        assert abs(e.mean()) < 5 * sen.noise_std / np.sqrt(n)
        assert abs(e.std(ddof=1) - sen.noise_std) < 5 * sen.noise_std / np.sqrt(2 * n)
    a, b = samples[0][1] - samples[0][2], samples[1][1] - samples[1][2]
    assert abs(np.corrcoef(a, b)[0, 1]) < 5 / np.sqrt(len(a))          # independent streams


def test_the_truth_readings_are_the_harmonic_steady_state(spec, healthy):
    """After 20 s at 8.6 rpm the noiseless accelerations settle to the harmonic solve's amplitude
    (1 %: the kernel blends the one-step maps at 8.6 rpm, between grid speeds)."""
    from rotor_twin.analysis.harmonic import sensor_response
    from rotor_twin.reduction import build_reduced
    from rotor_twin.reduction.sensors import sensor_map_of
    _, (_, _, _, samples) = healthy
    h = sensor_response(sensor_map_of(spec, build_reduced(spec, "lumped", 40), SENSORS[:2]), [8.6 * RPM])
    for s in range(2):
        ts, _, truth = samples[s]
        late = truth[ts >= 20e9]
        assert np.abs(late).max() == pytest.approx(h.amplitude[0, s], rel=0.01)


def test_same_seed_same_bits_other_seed_other_noise(spec):
    runs = []
    for seed in (3, 3, 4):
        keep = Keep()
        measure(spec, "lumped", 40, held(8.6, 1.0), SENSORS, keep, noise_seed=seed)
        runs.append(keep.cat()[3][0][1])
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


@pytest.mark.parametrize("fault", [FaultSpec("bearing_stiffness", "bearing_3", 10.0, factor=0.8),
                                   FaultSpec("bearing_damping", "bearing_3", 10.0, ramp_s=2.0, factor=1.1),
                                   FaultSpec("excitation_amplitude", "excitation", 10.0, factor=1.2),
                                   FaultSpec("excitation_phase", "excitation", 10.0, ramp_s=1.0, offset_rad=0.8)])
def test_a_fault_shows_in_the_true_forces_from_its_onset(spec, healthy, fault):
    _, (t_ns, f0, e0, s0) = healthy
    keep = Keep()
    measure(spec, "lumped", 40, held(8.6, 30.0), SENSORS, keep, noise_seed=7, faults=(fault,), decimate=4)
    _, f1, e1, s1 = keep.cat()
    before, after = t_ns < 10e9, t_ns >= 25e9
    np.testing.assert_array_equal(f1[before], f0[before])                  # the same run until the onset
    np.testing.assert_array_equal(s1[0][1][s1[0][0] < 10e9], s0[0][1][s0[0][0] < 10e9])
    change = np.abs(f1[after] - f0[after]).max(axis=0) / np.abs(f0[after]).max(axis=0)
    assert change[4:6].max() > 0.02                                         # bearing 3
    if fault.kind == "excitation_amplitude":                                # the truth excitation itself
        np.testing.assert_allclose(e1[after], 1.2 * e0[after], rtol=1e-12)
        np.testing.assert_allclose(f1[after], 1.2 * f0[after], rtol=0, atol=1e-6 * np.abs(f0).max())


def test_bearing_faults_need_physical_coordinates(spec):
    with pytest.raises(ConfigError, match="^faults: bearing faults need a truth model"):
        measure(spec, "sde", 8, held(8.6, 0.1), SENSORS, Keep(), faults=(FaultSpec("bearing_damping", "bearing_3",
                                                                                    0.05, factor=1.1),))


def test_a_rate_that_is_not_a_whole_number_of_steps_is_refused(spec):
    bad = (SensorSpec("a", 5.0, "x", "acceleration", 1e-4, 1500.0),)
    with pytest.raises(ConfigError, match=r"^sensors\[0\]\.sample_rate_hz: 1500 Hz is not a whole number of steps"):
        measure(spec, "lumped", 40, held(8.6, 0.1), bad, Keep())


def test_the_bag_reads_back_with_rosbags_and_mcap_ros2(spec, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    path = tmp_path / "run.mcap"
    keep = Keep()
    bag = MeasureBag(str(path), SENSORS, [b.name for b in spec.bearings], ["excitation"])

    def both(chunk):
        keep(chunk)
        bag(chunk)
    info = measure(spec, "lumped", 40, held(8.6, 0.5), SENSORS, both, noise_seed=1, decimate=10)
    bag.close()
    _, forces, _, samples = keep.cat()
    got = {}
    with open(path, "rb") as f:
        for _, channel, message, ros in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            if channel.topic.startswith("/sensors/"):
                t0 = ros.header.stamp.sec * 10**9 + ros.header.stamp.nanosec
                last = ros.points[-1].time_from_start                   # logged when its last sample is there
                assert message.log_time == t0 + last.sec * 10**9 + last.nanosec
                assert list(ros.joint_names) == [channel.topic.split("/")[-1]]
                for p in ros.points:
                    got.setdefault(channel.topic, []).append(
                        (t0 + p.time_from_start.sec * 10**9 + p.time_from_start.nanosec, p.positions[0]))
    for sen, (ts, v, _) in zip(SENSORS, samples):
        rows = got[f"/sensors/{sen.name}"]
        np.testing.assert_array_equal([r[0] for r in rows], ts)
        np.testing.assert_array_equal([r[1] for r in rows], v)
    with AnyReader([path]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics["/sensors/b2_ax"] == "trajectory_msgs/msg/JointTrajectory"
        assert topics["/truth/bearing_forces/bearing_2"] == "geometry_msgs/msg/WrenchStamped"
        n_b2 = sum(c.msgcount for c in reader.connections if c.topic == "/sensors/b2_ax")
        assert n_b2 == int(np.ceil(info["samples"][0] / 100))               # batches of 50 ms at 2 kHz
        conn = [c for c in reader.connections if c.topic == "/truth/bearing_forces/bearing_3"]
        fx = [reader.deserialize(raw, c.msgtype).wrench.force.x for c, _, raw in reader.messages(connections=conn)]
        np.testing.assert_array_equal(fx, forces[:, 4])


def test_cli_writes_a_bag_from_the_200_dof_truth(tmp_path):
    """``rotor-twin simulate ... --sensors FILE --noise-seed N --faults FILE --out run.mcap`` (2 s)."""
    faults = tmp_path / "faults.yaml"
    faults.write_text("faults:\n  - {kind: bearing_stiffness, target: bearing_3, factor: 0.8, time_s: 1.0}\n")
    out = tmp_path / "run.mcap"
    cmd = [sys.executable, "-m", "rotor_twin", "simulate", str(MODEL), "--method", "lumped", "--dof", "200",
           "--t-end", "2", "--dt", "0.0005", "--sensors", str(ROOT / "config" / "sensors_bearings_2_3.yaml"),
           "--noise-seed", "5", "--faults", str(faults), "--out", str(out), "--json", "--decimate", "20"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    info = json.loads(res.stdout)
    assert info["samples"] == [4001] * 4 and info["steps"] == 4001 and out.is_file()
    bad = subprocess.run(cmd[:-5] + ["--dt", "0.0003", "--out", str(tmp_path / "b.mcap")], capture_output=True,
                         text=True, timeout=900, cwd=ROOT)
    assert bad.returncode != 0 and "sample_rate_hz: 2000 Hz is not a whole number of steps" in bad.stderr


def test_a_faulty_spec_has_its_own_cache_identity():
    """The model caches key on ModelSpec.sha256: a spec with bearing faults applied must not share
    the healthy file's, and the same faults give the same one."""
    from rotor_twin.config import load_model
    from rotor_twin.config.faults import FaultSpec
    from rotor_twin.sim.measure import faulty_spec
    spec = load_model(MODEL)
    f = [FaultSpec("bearing_stiffness", "bearing_3", 0.0, factor=0.8)]
    a, b = faulty_spec(spec, f), faulty_spec(spec, list(f))
    other = faulty_spec(spec, [FaultSpec("bearing_stiffness", "bearing_3", 0.0, factor=0.9)])
    assert a.sha256 == b.sha256 and len({spec.sha256, a.sha256, other.sha256}) == 3
