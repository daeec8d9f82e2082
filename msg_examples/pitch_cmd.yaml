# type: std_msgs/msg/Float64
# Collective blade pitch command [rad] on /pitch_cmd; 0.0524 rad = 3 deg.
data: 0.0524
