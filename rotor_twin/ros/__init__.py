"""ROS 2 adapters, the nodes: with ``rotor_twin.bench``, the only part that imports rclpy or *_msgs."""
