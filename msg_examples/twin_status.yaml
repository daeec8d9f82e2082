# type: std_msgs/msg/Float64MultiArray
# twin_node's tick acknowledgement on /twin/status (replay_node waits for it in lock-step):
# [sim_time_s, ticks, late_ticks, inputs_received]; dim[0].label names the fields.
layout:
  dim:
    - {label: "sim_time_s,ticks,late_ticks,inputs_received", size: 4, stride: 1}
  data_offset: 0
data: [33.98, 3398.0, 0.0, 3399.0]
