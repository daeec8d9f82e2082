# type: std_msgs/msg/Float64
# Hub-height wind speed [m/s] on /wind_speed (input to the turbine model, unfiltered).
# Publish by hand: ros2 topic pub /wind_speed std_msgs/msg/Float64 "$(cat wind_speed.yaml)"
data: 12.0
