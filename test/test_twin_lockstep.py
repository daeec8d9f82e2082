"""A sensor batch's numbers read from its CDR bytes (rotor_twin.twin.batch_cdr), against rclpy's and rosbags'
deserialization of the same bytes: random batches, points with 0 or 2 positions, empty and long names,
negative offsets, truncated bytes and big-endian CDR (which fall back to deserializing)."""
import numpy as np

from rotor_twin.twin.batch_cdr import batch_numbers, batch_samples, decode_batch


def _random_batches(rng, count):
    from builtin_interfaces.msg import Duration, Time
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    for _ in range(count):
        m = JointTrajectory(joint_names=["x" * int(rng.integers(0, 9)) for _ in range(int(rng.integers(0, 3)))])
        m.header.stamp = Time(sec=int(rng.integers(0, 2**31 - 1)), nanosec=int(rng.integers(0, 10**9)))
        m.header.frame_id = "f" * int(rng.integers(0, 13))
        points = []
        for _ in range(int(rng.integers(0, 120))):
            sizes = [int(rng.integers(0, 3)) if rng.random() < 0.2 else 1, *(int(rng.integers(0, 3)) for _ in range(3))]
            arrays = [list(rng.standard_normal(k)) for k in sizes]
            points.append(JointTrajectoryPoint(positions=arrays[0], velocities=arrays[1], accelerations=arrays[2],
                                               effort=arrays[3], time_from_start=Duration(
                                                   sec=int(rng.integers(-3, 5)), nanosec=int(rng.integers(0, 10**9)))))
        m.points = points
        yield m


def _rosbags(store, m):
    """The same batch as a rosbags message (its own classes, no ROS)."""
    T = store.types
    Time, Duration = T["builtin_interfaces/msg/Time"], T["builtin_interfaces/msg/Duration"]
    header = T["std_msgs/msg/Header"](stamp=Time(sec=m.header.stamp.sec, nanosec=m.header.stamp.nanosec),
                                      frame_id=m.header.frame_id)
    point = T["trajectory_msgs/msg/JointTrajectoryPoint"]
    points = [point(positions=np.array(p.positions), velocities=np.array(p.velocities),
                    accelerations=np.array(p.accelerations), effort=np.array(p.effort),
                    time_from_start=Duration(sec=p.time_from_start.sec, nanosec=p.time_from_start.nanosec))
              for p in m.points]
    return T["trajectory_msgs/msg/JointTrajectory"](header=header, joint_names=list(m.joint_names), points=points)


def test_the_numbers_read_from_the_bytes_are_those_of_the_deserialized_message():
    from rclpy.serialization import deserialize_message, serialize_message
    from trajectory_msgs.msg import JointTrajectory

    from rotor_twin.replay.types import base_typestore
    store = base_typestore()
    rng = np.random.default_rng(0)
    for m in _random_batches(rng, 200):
        data = serialize_message(m)
        got = decode_batch(data, capacity=int(rng.integers(1, 300)))        # buffers grown when short
        ref = batch_samples(deserialize_message(data, JointTrajectory))
        assert got is not None and got[0] == ref[0]
        assert got[1].dtype == np.int64 and np.array_equal(got[1], ref[1])
        assert np.array_equal(got[2], np.array(ref[2], dtype=float))
        if len(m.points) > 4:
            assert decode_batch(data[:len(data) // 2]) is None                 # truncated: not read
        theirs = _rosbags(store, m)                                            # bytes written without ROS
        little = bytes(store.serialize_cdr(theirs, "trajectory_msgs/msg/JointTrajectory"))
        got = decode_batch(little)
        assert got[0] == ref[0] and list(got[1]) == ref[1] and list(got[2]) == ref[2]
        big = bytes(store.serialize_cdr(theirs, "trajectory_msgs/msg/JointTrajectory", little_endian=False))
        assert decode_batch(big) is None
        fb = batch_numbers(big, lambda d: store.deserialize_cdr(d, "trajectory_msgs/msg/JointTrajectory"))
        assert fb[0] == ref[0] and list(fb[1]) == ref[1] and list(fb[2]) == ref[2]
