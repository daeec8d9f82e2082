"""twin_node with the estimator, real rclpy across processes: bad sensor data (issue 17, Must show).

One node start on sim time, driven in lock-step by a test publisher of shaft speed, /clock and
trajectory_msgs/JointTrajectory batches (50 ms, 2 kHz, one sample per point, published when their
last sample is there): NaN, inf, absurd values and a wrong batch size on one sensor, one batch of
every sensor later than the delay, two batches out of order within it, and one sensor falling
silent.  What must show on /diagnostics and the outputs: every bad sample counted under its reason,
nothing NaN published, the silent sensor STALE and the estimates carrying on from the others.
"""
import math

import numpy as np
from ros_util import Peer, fresh_domain_id, wait_until
from test_twin_node import STALE, Driver, _qos, start_twin
from twin_util import TwinProbe, stop

from rotor_twin.resources import config_path

RPM = math.pi / 30
SENSORS = ("bearing_2_ax", "bearing_2_ay", "bearing_3_ax", "bearing_3_ay")
DT_NS, BATCH = 500_000, 100                       # 2 kHz, 50 ms
MS = 1_000_000


def batch(JointTrajectory, JointTrajectoryPoint, Duration, name, b, values):
    from builtin_interfaces.msg import Time
    t0 = b * BATCH * DT_NS
    msg = JointTrajectory(joint_names=[name])
    msg.header.stamp = Time(sec=t0 // 10**9, nanosec=t0 % 10**9)
    msg.header.frame_id = name
    msg.points = [JointTrajectoryPoint(positions=[float(v)] if np.ndim(v) == 0 else [float(x) for x in v],
                                       time_from_start=Duration(sec=0, nanosec=i * DT_NS))
                  for i, v in enumerate(values)]
    return msg


def test_bad_sensor_data_is_counted_a_silent_sensor_goes_stale_and_the_estimate_carries_on(tmp_path):
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import WrenchStamped
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    domain_id = fresh_domain_id()
    twin = start_twin(domain_id, tmp_path, use_sim_time=True, max_speed_rpm=10.0, **{
        "estimator.enabled": True, "estimator.sensors_file": str(config_path("sensors_bearings_2_3.yaml")),
        "estimator.grid_step_rpm": 2.5, "estimator.delay_s": 0.15, "estimator.settle_s": 0.1,
        "fatigue.enabled": False})
    try:
        with Peer(domain_id) as peer:
            probe = TwinProbe(peer)
            stds = []
            peer.node.create_subscription(WrenchStamped, "/bearing_force_std/bearing_1",
                                          lambda m: stds.append(m.wrench.force.x), _qos())
            drv = Driver(peer, probe)
            pubs = {n: peer.node.create_publisher(JointTrajectory, f"/sensors/{n}", _qos()) for n in SENSORS}
            drv.wait_matched(120.0)
            wait_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 30.0, "sensors matched")
            wait_until(lambda: peer.node.count_publishers("/twin/status") > 0, 180.0, "twin ready")
            rng = np.random.default_rng(5)
            y = 1e-4 * rng.standard_normal((40 * BATCH, 4))
            bad = {3: (10, np.nan), 4: (20, np.inf), 5: (30, 1e4)}     # batch: (sample, value) on bearing_2_ax

            def send(b, names=SENSORS):
                for i, n in enumerate(names):
                    vals = list(y[b * BATCH:(b + 1) * BATCH, i])
                    if n == "bearing_2_ax" and b in bad:
                        vals[bad[b][0]] = bad[b][1]
                    if n == "bearing_2_ax" and b == 6:
                        vals[40] = (1.0, 2.0)                            # a point with two positions
                    pubs[n].publish(batch(JointTrajectory, JointTrajectoryPoint, Duration, n, b, vals))

            held = {8: 15, 10: 11}                  # batch 8 sent with 15 (late), 10 with 11 (out of order)
            for j in range(1, 151):                 # 1.5 s of 10 ms /clock steps
                t_ns = j * 10 * MS
                drv.speed(8.6 * RPM)
                if t_ns % (BATCH * DT_NS) == 0:
                    b = t_ns // (BATCH * DT_NS) - 1
                    names = SENSORS if b < 16 else SENSORS[:3]          # bearing_3_ay falls silent at 0.8 s
                    if b not in held:
                        send(b, names)
                    for late, with_b in held.items():
                        if with_b == b:
                            send(late, names)
                drv.clock(t_ns * 1e-9)
            probe.wait_diag("rotor_twin: sensor bearing_3_ay", lambda r: r[0] == STALE, 10.0, "silent STALE")
            row = probe.wait_diag("rotor_twin: sensor bearing_2_ax",
                                  lambda r: float(probe.diag[-1][1]) >= 1.4, 10.0, "diagnostics at the end")
            counts = row[2]
            assert counts["non_finite"] == "2" and counts["absurd"] == "1" and counts["size"] == str(BATCH + 1), row
            assert counts["late"] == str(BATCH) and counts["out_of_order"] == "1", row
            assert probe.last_diag("rotor_twin: sensor bearing_2_ay")[0] == 0
            assert int(probe.last_diag("rotor_twin: sensor bearing_3_ay")[2]["late"]) == BATCH
            est = probe.last_diag("rotor_twin: estimator")
            assert est[0] == 0 and int(est[2]["steps"]) > 2000, est
            for b in probe.forces:
                f = probe.force_array(b)
                assert len(f) > 100 and np.all(np.isfinite(f)), b
                assert f[-1, 0] > 1.2, "the estimates carry on after bearing_3_ay fell silent"
            assert stds and np.all(np.isfinite(stds)) and min(stds) > 0
    finally:
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()


ESTIMATE_TOPICS = ("/bearing_forces/", "/bearing_force_std/", "/excitation/", "/excitation_identified",
                   "/estimator/status")


def _numbers(path):
    """{topic: {stamp: numbers}} of the estimator's outputs in a bag (WrenchStamped force x, y; arrays' data)."""
    from rotor_twin.replay import BagReader
    out = {}
    with BagReader(path) as bag:
        topics = [t for t in bag.topics() if t.startswith(ESTIMATE_TOPICS)]
        for m in bag.messages(topics):
            msg = m.message
            if hasattr(msg, "wrench"):
                key, v = _stamp(msg.header.stamp), (msg.wrench.force.x, msg.wrench.force.y)
            else:
                key, v = m.log_time_ns, tuple(msg.data)
            out.setdefault(m.topic, {})[key] = np.array(v)
    return out


def _stamp(s):
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


def test_lockstep_replay_into_twin_node_gives_the_estimates_of_rotor_twin_estimate(tmp_path):
    """Issue 17, item 7: a measurement bag (lumped mass 200 DOF, 8.6 rpm, excitation x 1.3 and + 45 deg,
    2 s) replayed lock-step (replay_node, rate 0) into twin_node with the estimator gives the estimates
    ``rotor-twin estimate --out est.mcap`` writes, to 1e-9 (they are one code: the node's loop)."""
    import json
    import subprocess
    import sys
    from types import SimpleNamespace

    from conftest import MODEL, ROOT
    from twin_util import start_entry

    from rotor_twin.config import load_model
    from rotor_twin.config.faults import FaultSpec
    from rotor_twin.config.sensor_file import load_sensors
    from rotor_twin.sim.measure import measure
    from rotor_twin.sim.measure_bag import MeasureBag
    sensors_file = config_path("sensors_bearings_2_3.yaml")
    spec = load_model(MODEL)
    bag = tmp_path / "run.mcap"
    dt, t_end, w = 5e-4, 2.0, 8.6 * RPM
    t = np.arange(int(round(t_end / dt)) + 1) * dt
    faults = (FaultSpec("excitation_amplitude", "excitation", 0.0, factor=1.3),
              FaultSpec("excitation_phase", "excitation", 0.0, offset_rad=np.pi / 4))
    writer = MeasureBag(str(bag), load_sensors(str(sensors_file), spec), [b.name for b in spec.bearings],
                        [e.name for e in spec.excitation])
    try:
        measure(spec, "lumped", 200, SimpleNamespace(t_s=t, omega_rad_s=np.full(len(t), w), theta_rad=w * t),
                writer.sensors, writer, noise_seed=4, faults=faults, decimate=4)
    finally:
        writer.close()
    est_bag = tmp_path / "est.mcap"
    res = subprocess.run([sys.executable, "-m", "rotor_twin", "estimate", str(MODEL), "--measurements", str(bag),
                          "--sensors", str(sensors_file), "--method", "sde", "--dof", "20", "--settle-s", "0.5",
                          "--score-from-s", "1",
                          "--out", str(est_bag), "--json"], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    domain_id = fresh_domain_id()
    rec = tmp_path / "twin.mcap"
    twin = start_twin(domain_id, tmp_path, use_sim_time=True, record_file=str(rec), **summary["twin_params"])
    topics = ["/shaft_speed", *(f"/sensors/{n}" for n in SENSORS)]
    replay = start_entry("replay_node", domain_id, {"bag": str(bag), "rate": 0.0, "topics": topics,
                                                    "wait_for_subscribers_s": 120.0}, log_path=tmp_path / "replay.log")
    try:
        assert replay.wait(360) == 0, (tmp_path / "replay.log").read_text()
    finally:
        stop(replay)
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()
    assert "0 ack timeouts" in (tmp_path / "replay.log").read_text()
    node, offline = _numbers(rec), _numbers(est_bag)
    assert sorted(node) == sorted(offline) and len(node) == 4 + 4 + 1 + 2, sorted(node)
    delay_ns, period_ns = 60 * MS, 10 * MS
    for topic, rows in node.items():
        theirs = offline[topic]
        # the node ends with the bag; estimate runs on estimator.delay_s after it to filter the last samples
        assert len(rows) > 150 and len(theirs) - len(rows) <= delay_ns // period_ns + 1, (topic, len(rows))
        assert set(rows) <= set(theirs), topic
        a = np.array([rows[k] for k in sorted(rows)])
        b = np.array([theirs[k] for k in sorted(rows)])
        err = np.abs(a - b) / np.maximum(np.max(np.abs(b), axis=0), 1e-300)     # relative to each column's largest
        assert np.all(err <= 1e-9), (topic, float(err.max()), np.argwhere(err > 1e-9)[:3])
    amp = offline["/excitation_identified"]
    assert abs(amp[max(amp)][0] / (1.3 * 20000.0) - 1) < 0.05        # the estimator worked: ~ x 1.3 identified
