# type: geometry_msgs/msg/WrenchStamped
# Moving-window peak on /bearing_force_peaks/bearing_2: force.x = max |fx|, force.y = max |fy| [N] over
# the last envelope_window_s (1 s by default); what the exceedance alarm compares with its limits.
header:
  stamp: {sec: 34, nanosec: 0}
  frame_id: bearing_2
wrench:
  force: {x: 35460.0, y: 36370.0, z: 0.0}
  torque: {x: 0.0, y: 0.0, z: 0.0}
