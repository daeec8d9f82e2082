# type: diagnostic_msgs/msg/DiagnosticArray
# Health of the twin on /diagnostics. level: 0 OK, 1 WARN, 2 ERROR, 3 STALE; values are strings.
header:
  stamp: {sec: 45, nanosec: 0}
  frame_id: ""
status:
  - level: 0
    name: "rotor_twin: real-time loop"
    message: on time
    hardware_id: rotor_twin
    values:
      - {key: step_time_us, value: "38.2"}
      - {key: deadline_misses, value: "0"}
      - {key: reduction, value: sde}
