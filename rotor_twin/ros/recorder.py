"""Record the twin's topics to a rosbag2 bag (MCAP storage), flushed so that a kill loses little.

Messages are serialised by rclpy's C serialiser and appended as raw CDR, each topic registered
with the QoS it is offered with (publishers) or subscribed with (inputs), as ``ros2 bag record``
stores it.  The bag writer closes its open chunk and flushes the file every
``flush_period_s / 2`` from a background thread, so a SIGKILL loses at most about that much data.
"""
from ..replay import BagWriter

__all__ = ["Recorder", "qos_dict", "type_name"]


def type_name(msg):
    """'pkg/msg/Type' of a ROS message instance."""
    cls = type(msg)
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def qos_dict(profile):
    """An rclpy QoSProfile in rosbag2's terms: history, depth, reliability, durability."""
    return {"history": profile.history.name.lower(), "depth": int(profile.depth),
            "reliability": profile.reliability.name.lower(), "durability": profile.durability.name.lower()}


class Recorder:
    """``write(topic, msg, t_ns, qos)``: one message at ROS time ``t_ns`` [ns]; ``close()`` completes the bag."""

    def __init__(self, path, flush_period_s, serialize):
        self.writer = BagWriter(path, chunk_size=64 * 1024, flush_period_s=flush_period_s)
        self.serialize = serialize
        self._types = {}

    def write(self, topic, msg, t_ns, qos=None):
        name = self._types.get(topic)
        if name is None:
            name = self._types[topic] = type_name(msg)
            self.writer.add_topic(topic, name, qos_dict(qos) if qos is not None else None)
        self.writer.write_serialized(topic, name, self.serialize(msg), int(t_ns))

    def close(self):
        self.writer.close()
