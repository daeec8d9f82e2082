# type: rosgraph_msgs/msg/Clock
# Simulation time on /clock (use_sim_time): 45.25 s after the start of the scenario.
clock: {sec: 45, nanosec: 250000000}
