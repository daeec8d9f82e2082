# type: std_msgs/msg/Float64
# Generator torque command [N m] on /generator_torque_cmd; 1.11e7 N m x 0.9006 rad/s = 10 MW.
data: 11100000.0
