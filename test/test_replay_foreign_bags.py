"""Bags nobody here wrote, replayed through replay_node into twin_node (issue 7).

Turbulent wind (IEC 61400-1 Kaimal spectrum, NTM class B, 11 m/s mean, fixed seed) is written by
third-party writers: ``rosbags``' rosbag2 Writer (MCAP and sqlite3 storage, bag directories) and
the official ``mcap_ros2`` writer (a bare .mcap), with wall-clock stamps (from 1.7e18 ns) at 20 Hz
and 100 Hz, and once with stamps from 0.  Each is replayed into its own twin_node (plant mode, sim
time, recording) in lock-step, one at a real-time factor (1x: with five twins at once on two
cores a faster replay outruns the twin, which then drops /clock stamps as a real-time twin must);
all runs share one module fixture and run at the same time, each on its own ROS_DOMAIN_ID.  The
recordings are read back with ``rosbags``.  What must hold:

- wall-clock stamps replay exactly as stamps from 0: bearing-2 peaks equal to 1e-9 relative;
- ``rotor-twin simulate --scenario <the same bag>`` gives those peaks within 0.5 % (MCAP and sqlite3);
- 20 Hz and 100 Hz bags of the same wind: the same number of force samples, peaks within 0.1 %;
- every recorded message finite, the outputs exactly at the publish rate on the step grid, the
  inputs all there with their original stamps, counts equal to the MCAP summary's.
"""
import json
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap_ros2.writer import Writer as McapRos2Writer
from ros_util import Peer, fresh_domain_id, ros_env, wait_until
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from twin_util import start_entry, stop

from rotor_twin.resources import config_path

WALL_NS = 1_700_000_000_123_456_789
DURATION_S = 20
PUBLISH_HZ = 100
DT_S = 1e-3
STORE = get_typestore(Stores.ROS2_HUMBLE)


def kaimal_wind(duration_s=DURATION_S, rate_hz=100, mean_m_s=11.0, seed=7, f_max_hz=2.0):
    """Longitudinal turbulence from the IEC 61400-1 Kaimal spectrum (NTM, class B: I_ref = 0.14).

    S(f) = 4 sigma^2 (L / V) / (1 + 6 f L / V)^(5/3), L = 8.1 * 42 m; random phases, fixed seed;
    components up to ``f_max_hz`` (an anemometer's bandwidth), so a 20 Hz and a 100 Hz bag hold
    the same wind (no aliasing).  Returns (t_s (n,), wind_m_s (n,)) at ``rate_hz`` from 0 to
    ``duration_s``, both ends.
    """
    n = duration_s * rate_hz + 1
    sigma = 0.14 * (0.75 * mean_m_s + 5.6)
    length = 8.1 * 42.0
    f = np.fft.rfftfreq(n, 1.0 / rate_hz)[1:]
    f = f[f <= f_max_hz]
    s = 4 * sigma ** 2 * (length / mean_m_s) / (1 + 6 * f * length / mean_m_s) ** (5 / 3)
    amp = np.sqrt(2 * s * (f[1] - f[0]))
    phase = np.random.default_rng(seed).uniform(0, 2 * np.pi, f.size)
    t = np.arange(n) / rate_hz
    u = (amp[:, None] * np.cos(2 * np.pi * f[:, None] * t[None, :] + phase[:, None])).sum(axis=0)
    return t, mean_m_s + u


def _cdr(value):
    return STORE.serialize_cdr(STORE.types["std_msgs/msg/Float64"](data=float(value)), "std_msgs/msg/Float64")


def write_rosbags(path, wind, rate_hz, start_ns, storage):
    step = 100 // rate_hz
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=8, storage_plugin=plugin) as w:
        conn = w.add_connection("/wind_speed", "std_msgs/msg/Float64", typestore=STORE)
        for k, v in enumerate(wind[::step]):
            w.write(conn, start_ns + k * (1_000_000_000 // rate_hz), _cdr(v))
    return path


def write_mcap_ros2(path, wind, rate_hz, start_ns):
    step = 100 // rate_hz
    with open(path, "wb") as f:
        writer = McapRos2Writer(f)
        schema = writer.register_msgdef("std_msgs/msg/Float64", "float64 data")
        for k, v in enumerate(wind[::step]):
            t = start_ns + k * (1_000_000_000 // rate_hz)
            writer.write_message("/wind_speed", schema, {"data": float(v)}, log_time=t, publish_time=t)
        writer.finish()
    return path


def _bags(tmp):
    _, wind = kaimal_wind()
    return {
        "mcap_wall_20hz": write_rosbags(tmp / "mcap_wall_20hz", wind, 20, WALL_NS, "mcap"),
        "mcap_zero_20hz": write_rosbags(tmp / "mcap_zero_20hz", wind, 20, 0, "mcap"),
        "sqlite_wall_20hz": write_rosbags(tmp / "sqlite_wall_20hz", wind, 20, WALL_NS, "sqlite3"),
        "official_wall_100hz": write_mcap_ros2(tmp / "official_wall_100hz.mcap", wind, 100, WALL_NS),
    }


RUNS = {   # name: (bag, replay rate)
    "wall": ("mcap_wall_20hz", 0.0),
    "zero": ("mcap_zero_20hz", 0.0),
    "sqlite": ("sqlite_wall_20hz", 0.0),
    "hz100": ("official_wall_100hz", 0.0),
    "rate": ("mcap_wall_20hz", 1.0),
}


def _simulate(bag):
    cmd = [sys.executable, "-m", "rotor_twin", "simulate", str(config_path("turbine_10mw.yaml")), "--method", "sde",
           "--dof", "20", "--dt", str(DT_S), "--scenario", str(bag), "--json"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=ros_env(0, OPENBLAS_NUM_THREADS="1"))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Every replay and both simulate runs at once; returns {name: result dict}."""
    tmp = tmp_path_factory.mktemp("foreign")
    bags = _bags(tmp)
    procs = {}
    for name in RUNS:
        domain = fresh_domain_id()
        rec = tmp / f"rec_{name}"
        twin = start_entry("twin_node", domain, {"use_sim_time": True, "mode": "plant", "dof": 20, "dt_s": DT_S,
                                                 "publish_rate_hz": float(PUBLISH_HZ), "record_file": str(rec)},
                           log_path=tmp / f"twin_{name}.log")
        procs[name] = {"twin": twin, "domain": domain, "rec": rec}
    sims = {key: _simulate(bags[key]) for key in ("mcap_wall_20hz", "sqlite_wall_20hz")}
    for name, (bag, rate) in sorted(RUNS.items(), key=lambda kv: kv[1][1]):   # lock-step first
        p = procs[name]
        if rate > 0:      # a real-time replay does not wait for anyone: start it once the twin is ready
            log, twin = tmp / f"twin_{name}.log", p["twin"]
            wait_until(lambda log=log, twin=twin: "ready in" in log.read_text() or twin.poll() is not None, 300,
                       "twin ready")
            p["watch"] = _StatusWatch(p["domain"])
        p["replay"] = start_entry("replay_node", p["domain"], {"bag": str(bags[bag]), "rate": rate,
                                                              "topics": ["/wind_speed"]},
                                  log_path=tmp / f"replay_{name}.log")
    out = {"bags": bags}
    deadline = time.monotonic() + 400
    for name, p in procs.items():
        twin, replay = p["twin"], p["replay"]
        try:
            replay.wait(max(deadline - time.monotonic(), 1))
            if RUNS[name][1] > 0:     # the twin may lag a real-time replay: let it take the last /clock
                p["watch"].wait_for(WALL_NS + DURATION_S * 1_000_000_000, 60.0)
        finally:
            stop(replay)
            twin_rc = stop(twin, 30)
        out[name] = {"replay_rc": replay.returncode, "twin_rc": twin_rc, "rec": p["rec"],
                     "replay_log": (tmp / f"replay_{name}.log").read_text(),
                     "twin_log": (tmp / f"twin_{name}.log").read_text()}
    for key, proc in sims.items():
        stdout, stderr = proc.communicate(timeout=max(deadline - time.monotonic(), 1))
        assert proc.returncode == 0, stderr
        out["simulate_" + key] = json.loads(stdout)
    return out


class _StatusWatch:
    """A Peer on a twin's domain that keeps the latest exact sim time of twin/status [ns]."""

    def __init__(self, domain):
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64MultiArray
        self.peer, self.latest_ns = Peer(domain), None
        self.peer.node.create_subscription(Float64MultiArray, "/twin/status", self._on_status,
                                           QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))

    def _on_status(self, m):
        self.latest_ns = int(m.data[4]) * 1_000_000_000 + int(m.data[5])

    def wait_for(self, t_ns, timeout_s):
        try:
            wait_until(lambda: self.latest_ns is not None and self.latest_ns >= t_ns, timeout_s,
                       "the twin at the end of the bag")
        finally:
            self.peer.close()


def _read(rec):
    """Recording read with rosbags: {topic: [(log_time_ns, message), ...]}."""
    from rotor_twin.replay.types import bag_typestore
    topics = {}
    with Reader(rec) as bag:
        store = bag_typestore((c.msgtype, c.msgdef.data) for c in bag.connections)
        for conn, t, data in bag.messages():
            topics.setdefault(conn.topic, []).append((t, store.deserialize_cdr(data, conn.msgtype)))
    return topics


def _peaks(recording, bearing="bearing_2"):
    return np.array([(m.wrench.force.x, m.wrench.force.y)
                     for _, m in recording[f"/bearing_force_peaks/{bearing}"]]).max(axis=0)


@pytest.fixture(scope="module")
def recordings(runs):
    for name in RUNS:
        r = runs[name]
        assert r["replay_rc"] == 0 and r["twin_rc"] == 0, (name, r["replay_log"][-2000:], r["twin_log"][-2000:])
        assert "Traceback" not in r["replay_log"] + r["twin_log"], name
    return {name: _read(runs[name]["rec"]) for name in RUNS}


def test_every_run_finishes_in_lock_step_without_timeouts(runs, recordings):
    for name, (_, rate) in RUNS.items():
        log = runs[name]["replay_log"]
        assert ("0 ack timeouts" in log and "the twin is ready" in log) if rate == 0.0 else ("rate 1x" in log), \
            (name, log[-1500:])


def test_wall_clock_stamps_replay_exactly_as_stamps_from_zero(recordings):
    wall, zero = recordings["wall"], recordings["zero"]
    np.testing.assert_allclose(_peaks(wall), _peaks(zero), rtol=1e-9, atol=0)
    for b in ("bearing_1", "bearing_3", "bearing_4"):
        np.testing.assert_allclose(_peaks(wall, b), _peaks(zero, b), rtol=1e-9, atol=0)
    fw = np.array([(m.wrench.force.x, m.wrench.force.y) for _, m in wall["/bearing_forces/bearing_2"]])
    fz = np.array([(m.wrench.force.x, m.wrench.force.y) for _, m in zero["/bearing_forces/bearing_2"]])
    assert fw.shape == fz.shape
    np.testing.assert_allclose(fw, fz, rtol=1e-9, atol=1e-9 * np.abs(fz).max())
    print(f"\nbearing-2 peaks, wall-clock stamps: {_peaks(wall)} N; from 0: {_peaks(zero)} N")


@pytest.mark.parametrize("run, bag", [("wall", "mcap_wall_20hz"), ("sqlite", "sqlite_wall_20hz")])
def test_lockstep_twin_matches_simulate_of_the_same_bag(runs, recordings, run, bag):
    ref = next(b for b in runs["simulate_" + bag]["bearings"] if b["name"] == "bearing_2")
    twin = _peaks(recordings[run])
    rel = np.abs(twin / np.array([ref["fx_peak_n"], ref["fy_peak_n"]]) - 1)
    print(f"\n{run}: twin bearing-2 peaks {twin} N, simulate {ref['fx_peak_n']:.1f}, {ref['fy_peak_n']:.1f} N, "
          f"rel. difference {rel}")
    assert np.all(rel < 0.005), rel


def test_sqlite3_bag_gives_the_recording_of_the_mcap_bag(recordings):
    np.testing.assert_allclose(_peaks(recordings["sqlite"]), _peaks(recordings["wall"]), rtol=1e-9, atol=0)


def test_20_hz_and_100_hz_bags_give_the_same_samples(recordings):
    a, b = recordings["wall"], recordings["hz100"]
    n = DURATION_S * PUBLISH_HZ + 1
    assert len(a["/bearing_forces/bearing_2"]) == len(b["/bearing_forces/bearing_2"]) == n
    assert [t for t, _ in a["/bearing_forces/bearing_2"]] == [t for t, _ in b["/bearing_forces/bearing_2"]]
    rel = np.abs(_peaks(b) / _peaks(a) - 1)
    print(f"\n20 Hz vs 100 Hz bag: bearing-2 peaks {_peaks(a)} vs {_peaks(b)} N, rel. difference {rel}")
    assert np.all(rel < 0.001), rel


def test_recording_is_complete_finite_on_the_grid_with_original_input_stamps(runs, recordings):
    period_ns = 1_000_000_000 // PUBLISH_HZ
    for name, (bag, _) in RUNS.items():
        rec = recordings[name]
        start = 0 if "zero" in bag else WALL_NS
        rate_hz = 100 if "100hz" in bag else 20
        forces = rec["/bearing_forces/bearing_2"]
        stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for _, m in forces]
        assert stamps == [t for t, _ in forces], name                      # stamped with its own sim time
        assert stamps == [start + k * period_ns for k in range(DURATION_S * PUBLISH_HZ + 1)], name
        for topic, rows in rec.items():
            for _, m in rows:
                values = ([m.wrench.force.x, m.wrench.force.y] if hasattr(m, "wrench") else
                          list(m.data) if hasattr(m, "layout") else [m.data] if hasattr(m, "data") else [])
                assert np.all(np.isfinite(values)), (name, topic)
        wind = [t for t, _ in rec["/wind_speed"]]                          # every input, its original stamp
        assert wind == [start + k * (1_000_000_000 // rate_hz) for k in range(DURATION_S * rate_hz + 1)], name
        assert len(rec["/clock"]) == DURATION_S * rate_hz + 1
        status = rec["/twin/status"][-1][1].data
        assert status[3] == len(wind), (name, status)                      # inputs_received: none lost
        assert {"/diagnostics", "/modal_states", "/twin/status", "/clock"} <= set(rec)


def test_rosbags_reads_every_message_the_mcap_summary_counts(runs):
    from mcap.reader import make_reader
    rec = runs["wall"]["rec"]
    (mcap_file,) = rec.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        summary = make_reader(f).get_summary()
    stats = summary.statistics
    counts = {ch.topic: stats.channel_message_counts[cid] for cid, ch in summary.channels.items()}
    with Reader(rec) as bag:
        read = {}
        for conn, _, _ in bag.messages():
            read[conn.topic] = read.get(conn.topic, 0) + 1
        assert bag.message_count == sum(read.values())
        assert read == counts == {c.topic: c.msgcount for c in bag.connections}
        for conn in bag.connections:
            assert conn.ext.offered_qos_profiles, conn.topic                  # QoS recorded per topic
    read = sum(read.values())
    # per output instant: 4 forces, modal states and 4 plant topics; the 4 peaks at peaks_rate_hz (10 Hz)
    assert read == stats.message_count > 9 * (DURATION_S * PUBLISH_HZ + 1) + 4 * DURATION_S * 10
