"""Read and write rosbag2 bags (MCAP and sqlite3 storage) with no ROS installation.

Reading goes through ``rosbags`` (bag directories, split bags, bare ``.mcap`` and ``.db3`` files,
CDR through its typestore), with the official ``mcap`` stream reader for recovering a truncated
MCAP; writing through the official ``mcap`` writer in rosbag2's layout.  Nothing here imports
rclpy, so bags can be produced and analysed on any machine::

    from rotor_twin.replay import BagWriter, BagReader, read_float64_series

    with BagWriter("run") as bag:                     # a bag directory: run/run_0.mcap, metadata.yaml
        bag.write("/wind_speed", "std_msgs/msg/Float64", {"data": 12.0}, log_time_ns=0)
    t_s, wind_m_s = read_float64_series("run", "/wind_speed")

Every problem with a bag raises :class:`BagError` with a one-line message.
"""
from .reader import BagError, BagMessage, BagReader, RawMessage, read_float64_series
from .writer import BagWriter

__all__ = ["BagError", "BagMessage", "BagReader", "BagWriter", "RawMessage", "read_float64_series"]
