# Generated from los_interfaces_py/scenarios for scenario 6.3b by
#   python -m los_interfaces_py.params <workspace root>
# Use with: ros2 run <pkg> <node> --ros-args --params-file <this file> [-p use_sim_time:=true]
# time_origin -1: scenario time t = 0 is each node's first sample (wall or sim time).
observer:
  ros__parameters:
    sample_time: 0.1
    time_origin: -1.0
    observer_position: [-10.0, -10.0]
    robot_speed: -10.3
    delay_steps: 0
    predictor: true
    correction_gain: 0.5
    target_accel_std: 0.2
    robot_accel_std: 1.0
    initial_velocity_std: 10.0
    min_sigma_range: 0.01
    min_sigma_bearing: 0.0001
    innovation_gate: 0.0
    track_reset_after: 3
    noise_window: 0
    noise_max_scale: 10000.0
    converted_within: 0.0
    fusion: scalar
    target_model: ncv
    robot_model: ncv
    turn_rate_std: 0.05
    mode_sojourn: 10.0
    initial_turn_rate_std: 0.1
    imm_accel_std: 0.0
    commanded_accel_std: 0.3
    delay_compensation: full
    health_window: 0
    health_probability: 0.9999
    health_recovery_probability: 0.99
    sensors: [sensor_1, sensor_2]
    sensor_1:
      position: [-10.0, -10.0]
      sigma_range: 2.0
      sigma_bearing: 0.01
      rate: 10.0
      seed: 1
    sensor_2:
      position: [40.0, -30.0]
      sigma_range: 1.0
      sigma_bearing: 0.02
      rate: 10.0
      seed: 2
