# type: std_msgs/msg/Float64MultiArray
# Modal state of the reduced model on /modal_states: a 2 x n array in row-major order,
# row 0 = modal coordinates q, row 1 = their rates qdot (here n = 4 modes).
# dim[0] "q_qdot" (size 2, stride 2 n), dim[1] "mode" (size n, stride n); data[i * n + j].
layout:
  dim:
    - {label: q_qdot, size: 2, stride: 8}
    - {label: mode, size: 4, stride: 4}
  data_offset: 0
data: [1.2e-05, -3.4e-06, 5.0e-07, 0.0, 2.1e-04, 7.7e-05, -1.0e-06, 0.0]
