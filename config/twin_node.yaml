# Parameters of twin_node (ros2 run rotor_twin twin_node --ros-args --params-file config/twin_node.yaml).
# SI units (rad/s, N, m, s); rpm only where a name says so.  Every parameter of rotor_twin/twin/settings.py
# (TwinSettings) is here with its default; test/test_twin_settings.py checks that they agree.
twin_node:
  ros__parameters:
    model_file: ""                                    # model file (YAML); empty: the packaged 10 MW model
    method: sde                                       # shaft model: lumped, static, sde, cb or cm
    dof: 0                                            # DOF as the paper counts them (0: the model file's default)
    dt_s: 0.0005                                      # integration step [s]
    publish_rate_hz: 100.0                            # tick and publish rate [Hz]
    peaks_rate_hz: 10.0                               # bearing_force_peaks (and, on wall time, twin/status) publish rate [Hz] (at most publish_rate_hz)
    mode: follow                                      # follow: shaft speed comes in on a topic; plant: the twin integrates the driveline itself and publishes the speed
    controller: builtin                               # plant mode: builtin controllers, external commands, or external with fallback to builtin when commands go stale
    command_timeout_s: 0.5                            # external commands older than this are stale [s]
    shaft_speed_topic: shaft_speed                    # shaft speed, std_msgs/Float64 [rad/s]
    wind_speed_topic: wind_speed                      # wind speed, std_msgs/Float64 [m/s]
    generator_torque_cmd_topic: generator_torque_cmd  # plant mode: torque command [N m]
    pitch_cmd_topic: pitch_cmd                        # plant mode: collective pitch command [rad]
    bearing_forces_topic: bearing_forces              # prefix: WrenchStamped per bearing at <prefix>/<bearing>
    bearing_peaks_topic: bearing_force_peaks          # prefix: moving-window peak |force| per bearing and axis, WrenchStamped at <prefix>/<bearing>
    modal_states_topic: modal_states                  # Float64MultiArray, 2 x n: q then qdot
    status_topic: twin/status                         # Float64MultiArray [sim_time_s, ticks, late_ticks, inputs_received, sim_time_sec, sim_time_nanosec, matched_inputs, outputs] after every tick (replay_node's lock-step acknowledgement)
    initial_speed_rpm: 0.0                            # plant mode: initial rotor speed [rpm]
    wind_filter_time_constant_s: 5.0                  # plant mode: rotor-effective wind filter 1/(tau s + 1) [s] (the paper's 5 s)
    max_speed_rpm: 25.7                               # speeds above this are rejected as absurd [rpm] (3 x rated)
    speed_timeout_s: 0.5                              # no accepted speed for this long: STALE [s]
    envelope_window_s: 1.0                            # moving window of the published peak forces [s]
    diagnostics_rate_hz: 2.0                          # /diagnostics publish rate [Hz]
    record_file: ""                                   # record inputs and outputs to this rosbag2 bag directory (MCAP; *.mcap: one file; empty: none)
    record_flush_period_s: 0.5                        # recording: flush to disk at least this often [s]
    cache_dir: ""                                     # cache of built models keyed by model-file content (empty: ~/.cache/rotor_twin/models; 'off': no cache)
    alarm:
      warn_force_n: [30000.0]                         # WARN limit per bearing [N] (one value: all bearings)
      error_force_n: [40000.0]                        # ERROR limit per bearing [N] (one value: all)
      hysteresis: 0.1                                 # a level clears below limit x (1 - hysteresis) [-]
      on_delay_s: 0.2                                 # above a limit this long before the level rises [s]
      off_delay_s: 1.0                                # below the clear level this long before it falls [s]
    predict:
      enabled: true                                   # forecast exceedances from the steady-state response and speed trend
      horizon_s: 30.0                                 # look-ahead of the forecast [s]
      trend_window_s: 2.0                             # speed-trend fit window [s]
    fatigue:
      enabled: true                                   # count rainflow cycles of every bearing force online and publish bearing_damage
      topic: bearing_damage                           # Float64MultiArray 5 x channels: DEL window, DEL run [N], damage [-], damage rate [1/h], remaining life [h]
      publish_rate_hz: 1.0                            # bearing_damage publish rate [Hz]
      window_s: 600.0                                 # moving window of the DEL and the damage rate [s]
      window_blocks: 10                               # the window is counted in this many consecutive blocks
      warn_remaining_life_h: 43830.0                  # WARN below this remaining life at the current damage rate [h] (5 years)
      error_remaining_life_h: 8766.0                  # ERROR below this remaining life [h] (1 year)
      state_file: ""                                  # accumulated damage persists here (JSON, atomic writes; empty: not persisted)
      save_period_s: 10.0                             # write the state file at least this often [s]
    estimator:
      enabled: false                                  # correct the twin with the vibration sensors (Kalman filter): the published bearing forces become estimates
      sensors_file: ""                                # the sensors (a YAML sensors list; empty: the model file's sensors section), sampling at 1 / dt_s
      sensors_topic: sensors                          # prefix: trajectory_msgs/JointTrajectory batches at <prefix>/<sensor>
      force_std_topic: bearing_force_std              # prefix: WrenchStamped per bearing, force x, y the estimates' stds [N]
      excitation_topic: excitation                    # prefix: WrenchStamped per source (F_x, F_y [N]); <prefix>_identified: amplitude [N], phase [rad], stds
      status_topic: estimator/status                  # Float64MultiArray of the estimator's numbers, with every estimate
      variant: steady                                 # steady: blended steady-state gains; full: covariance update every step
      delay_s: 0.06                                   # the filter runs this far behind the twin: samples up to this late are used [s]
      future_tolerance_s: 0.1                         # samples stamped further ahead of the twin's time are counted and dropped [s]
      sensor_timeout_s: 0.25                          # no sample from a sensor for this long: STALE [s]
      gate_sigma: 0.0                                 # per-sample Mahalanobis gate [-] (0: no gate)
      settle_s: 5.0                                   # steady variant: the first seconds with the full covariance update [s]
      baseline_s: 120.0                               # fault detection learns the healthy NIS and amplitudes over this time [s]
      alarms_per_day: 1.0                             # false-alarm budget of the fault detection [1/day]
      model_error: 0.0002                             # relative one-step model error of the process noise [-]
      amplitude_walk: 0.002                           # random-walk rate of the excitation amplitude factors [1/sqrt(s)]
      grid_step_rpm: 0.25                             # speed grid of the filter tables, 0 to max_speed_rpm [rpm]
