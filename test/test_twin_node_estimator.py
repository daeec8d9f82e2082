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
