# type: geometry_msgs/msg/WrenchStamped
# Bearing force on /bearing_forces/bearing_2 (one topic per bearing): force [N] on the bearing, x horizontal, y up
# (z along the shaft, 0); torque [N m] is not modelled and stays 0.  header.frame_id names the bearing.
header:
  stamp: {sec: 45, nanosec: 0}
  frame_id: bearing_2
wrench:
  force: {x: 12000.0, y: -34000.0, z: 0.0}
  torque: {x: 0.0, y: 0.0, z: 0.0}
