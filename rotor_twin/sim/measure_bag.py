"""Write a truth run's measurements to a rosbag2 bag (MCAP) without rclpy (issue 17, item 3).

Topics:

- ``/sensors/<name>``, ``trajectory_msgs/msg/JointTrajectory``: one topic per sensor, a batch of
  :data:`BATCH_S` of samples per message.  ``header.stamp`` is the first sample's time,
  ``joint_names`` = [sensor name], and each point holds one sample: ``positions`` = [reading]
  [m, m/s or m/s^2] at ``header.stamp + time_from_start``.  Why this type: sensors sample at
  1-2 kHz, so one message per sample would cost a message header per float; the standard
  interfaces have no "stamped batch of samples" type, and JointTrajectory is the standard type
  (in every ROS 2 install) that carries a stamp, named channels and exact per-sample time offsets
  in float64 (LaserScan has a fixed increment but float32 "ranges"; Float64MultiArray has no
  stamp).  One topic per sensor lets each have its own rate and go stale on its own.
- ``/truth/bearing_forces/<bearing>`` (WrenchStamped, force x and y [N]), ``/truth/excitation/<source>``
  (WrenchStamped: the source's F_x, F_y [N]) and ``/shaft_speed`` (Float64 [rad/s]) at every truth row.

Log times are the stamps (int ns), except a sensor batch's: the time of its last sample, when a
driver could first publish it (``header.stamp`` stays the first sample's), so a lock-step replay
hands twin_node each batch at the /clock its last sample belongs to, as a live sensor would.
"""
import numpy as np

from ..replay import BagWriter
from ..replay.types import FLOAT64, WRENCH_STAMPED

__all__ = ["MeasureBag", "JOINT_TRAJECTORY", "BATCH_S", "sensor_topic"]

JOINT_TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
BATCH_S = 0.05
"""Samples per message: this long a stretch of each sensor's samples [s] (100 samples at 2 kHz)."""


def sensor_topic(name):
    return f"/sensors/{name}"


def _stamp(ns):
    ns = int(ns)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


class MeasureBag:
    """A consumer of :func:`~rotor_twin.sim.measure.measure` chunks that writes them to ``path``.

    ``path`` ends in ``.mcap`` (one file) or names a bag directory.  Call :meth:`close` at the end
    (it writes the last, shorter batches).
    """

    def __init__(self, path, sensors, bearing_names, source_names):
        self.bag = BagWriter(path)
        self.sensors = list(sensors)
        self.bearings = list(bearing_names)
        self.sources = list(source_names)
        self.batch = [max(int(round(BATCH_S * s.sample_rate_hz)), 1) for s in self.sensors]
        self.pending = [(np.zeros(0, dtype=np.int64), np.zeros(0)) for _ in self.sensors]
        self.messages = 0

    def __call__(self, chunk):
        for k, ns in enumerate(chunk.t_ns):
            ns = int(ns)
            self.bag.write("/shaft_speed", FLOAT64, {"data": float(chunk.omega_rad_s[k])}, ns)
            for b, name in enumerate(self.bearings):
                self._wrench(f"/truth/bearing_forces/{name}", name, ns, chunk.forces_n[k, 2 * b:2 * b + 2])
            for s, name in enumerate(self.sources):
                self._wrench(f"/truth/excitation/{name}", name, ns, chunk.excitation_n[k, 2 * s:2 * s + 2])
        for i, (t_ns, value, _) in enumerate(chunk.samples):
            pt, pv = self.pending[i]
            pt, pv = np.concatenate([pt, t_ns]), np.concatenate([pv, value])
            n = self.batch[i]
            full = (len(pt) // n) * n
            for a in range(0, full, n):
                self._batch(i, pt[a:a + n], pv[a:a + n])
            self.pending[i] = (pt[full:], pv[full:])

    def _wrench(self, topic, frame, ns, f):
        self.bag.write(topic, WRENCH_STAMPED, {"header": {"stamp": _stamp(ns), "frame_id": frame},
                                               "wrench": {"force": {"x": float(f[0]), "y": float(f[1]), "z": 0.0},
                                                          "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}, ns)
        self.messages += 1

    def _batch(self, i, t_ns, values):
        name = self.sensors[i].name
        t0 = int(t_ns[0])
        points = [{"positions": [float(v)], "time_from_start": _stamp(int(t) - t0)} for t, v in zip(t_ns, values)]
        self.bag.write(sensor_topic(name), JOINT_TRAJECTORY,
                       {"header": {"stamp": _stamp(t0), "frame_id": name}, "joint_names": [name], "points": points},
                       int(t_ns[-1]))
        self.messages += 1

    def close(self):
        for i, (pt, pv) in enumerate(self.pending):
            if len(pt):
                self._batch(i, pt, pv)
        self.pending = [(np.zeros(0, dtype=np.int64), np.zeros(0)) for _ in self.sensors]
        self.bag.close()
