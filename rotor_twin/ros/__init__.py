"""ROS 2 adapters: the only part of rotor_twin that imports rclpy or *_msgs."""
