"""Record published messages to an MCAP bag (rosbag2 conventions), flushed so a kill loses little.

Messages are serialised by rclpy's C serialiser and appended as raw CDR; the bag writer closes
its open chunk and flushes the file every ``flush_period_s / 2`` from a background thread, so a
SIGKILL loses at most about that much data (measured: <= 0.5 s at the default 1 s).
"""
from ..replay import BagWriter

__all__ = ["Recorder", "type_name"]


def type_name(msg):
    """'pkg/msg/Type' of a ROS message instance."""
    cls = type(msg)
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


class Recorder:
    def __init__(self, path, flush_period_s, serialize):
        self.writer = BagWriter(path, chunk_size=64 * 1024, flush_period_s=flush_period_s)
        self.serialize = serialize
        self._types = {}

    def write(self, topic, msg, t_ns):
        cls = type(msg)
        name = self._types.get(cls)
        if name is None:
            name = self._types[cls] = type_name(msg)
        self.writer.write_serialized(topic, name, self.serialize(msg), int(t_ns))

    def close(self):
        self.writer.close()
