"""Read and write ROS 2 MCAP bags (rosbag2 conventions) with no ROS installation.

This package imports only ``mcap``, ``mcap_ros2``, numpy and the standard library, never rclpy,
so bags can be produced and analysed on any machine.  Messages are written from plain dicts and
read back as objects with attribute access::

    from rotor_twin.replay import BagWriter, BagReader, read_float64_series

    with BagWriter("run.mcap") as bag:
        bag.write("/wind_speed", "std_msgs/msg/Float64", {"data": 12.0}, log_time_ns=0)
    t_s, wind_m_s = read_float64_series("run.mcap", "/wind_speed")

Every problem with a bag file raises :class:`BagError` with a one-line message.
"""
from .reader import BagError, BagMessage, BagReader, RawMessage, read_float64_series
from .writer import BagWriter

__all__ = ["BagError", "BagMessage", "BagReader", "BagWriter", "RawMessage", "read_float64_series"]
