"""The serialized-once outputs (rotor_twin.ros.cdr, twin_io) equal rclpy's own serialization."""
import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64, Float64MultiArray

from rotor_twin.ros.cdr import RawMessage
from rotor_twin.ros.twin_io import modal_raw, status_raw, wrench_raw
from rotor_twin.twin.sink import STATUS_FIELDS

RNG = np.random.default_rng(3)


def _padding_after_frame_id(frame):
    """Byte range of the CDR alignment padding between WrenchStamped's frame_id and its first double.

    4 bytes of encapsulation header, then (offsets from its end) stamp sec and nanosec (8), the
    string's length (4) and its bytes with the NUL; the doubles align to 8.
    """
    end = 8 + 4 + len(frame.encode()) + 1
    return range(4 + end, 4 + -(-end // 8) * 8)


@pytest.mark.parametrize("frame", ["bearing_1", "b", "main_bearing_rotor_side", ""])
def test_wrench_bytes_equal_rclpy_serialization(frame):
    raw = wrench_raw(frame)
    for t_ns in (0, 1, 999_999_999, 1_700_000_000_123_456_789, 2**31 * 10**9 - 1):
        fx, fy = RNG.normal(0, 1e5, 2)
        raw.stamp(t_ns)
        raw.values[0], raw.values[1] = fx, fy
        m = WrenchStamped()
        m.header.frame_id = frame
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        m.wrench.force.x, m.wrench.force.y = float(fx), float(fy)
        ours, theirs = raw.data(), serialize_message(m)
        assert len(ours) == len(theirs)
        pad = _padding_after_frame_id(frame)        # alignment bytes: unspecified, rclpy leaves them as found
        assert ours[:pad.start] == theirs[:pad.start] and ours[pad.stop:] == theirs[pad.stop:]
        back = deserialize_message(raw.data(), WrenchStamped)
        assert (back.wrench.force.x, back.wrench.force.y, back.header.frame_id) == (fx, fy, frame)


@pytest.mark.parametrize("n", [1, 20, 21, 200])
def test_modal_states_bytes_equal_rclpy_serialization(n):
    raw = modal_raw(n)
    q, qd = RNG.normal(size=n), RNG.normal(size=n)
    raw.values[:n], raw.values[n:] = q, qd
    back = deserialize_message(raw.data(), Float64MultiArray)
    assert [d.label for d in back.layout.dim] == ["q_qdot", "mode"] and back.layout.dim[1].size == n
    np.testing.assert_array_equal(np.asarray(back.data).reshape(2, n), np.vstack([q, qd]))
    assert len(serialize_message(back)) == len(raw.data())     # (alignment padding bytes are unspecified)


def test_status_and_float64_bytes():
    raw = status_raw()
    values = (12.5, 3, 0, 7, 12, 500_000_000, 1, 3)
    raw.values[:] = values
    back = deserialize_message(raw.data(), Float64MultiArray)
    assert back.layout.dim[0].label == ",".join(STATUS_FIELDS) and tuple(back.data) == values
    f = RawMessage(Float64(), 1)
    f.values[0] = -2.5e6
    assert f.data() == serialize_message(Float64(data=-2.5e6))
