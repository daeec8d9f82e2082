# type: std_msgs/msg/Float64
# Shaft (rotor) speed omega [rad/s] on /shaft_speed; 0.9006 rad/s = 8.6 rpm, the rated speed.
data: 0.9006
