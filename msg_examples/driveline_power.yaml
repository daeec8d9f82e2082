# type: std_msgs/msg/Float64
# Plant mode: electric power [W] on /driveline/power (also /driveline/pitch [rad], /driveline/generator_torque [N m]).
data: 10000000.0
