# Generated from los_interfaces_py/scenarios for scenario 6.3b by
#   python -m los_interfaces_py.params <workspace root>
# Use with: ros2 run <pkg> <node> --ros-args --params-file <this file> [-p use_sim_time:=true]
# time_origin -1: scenario time t = 0 is each node's first sample (wall or sim time).
target_sim:
  ros__parameters:
    sample_time: 0.1
    time_origin: -1.0
    motion_type: time_varying_heading
    speed: 1.52
    start: [160.0, 160.0]
    heading0: 2.5
    amplitude: 0.8
    angular_frequency: 0.1
    heading_rate: 0.0
sensor_1:
  ros__parameters:
    sample_time: 0.1
    time_origin: -1.0
    sensor_1:
      position: [-10.0, -10.0]
      sigma_range: 2.0
      sigma_bearing: 0.01
      rate: 10.0
      seed: 1
sensor_2:
  ros__parameters:
    sample_time: 0.1
    time_origin: -1.0
    sensor_2:
      position: [40.0, -30.0]
      sigma_range: 1.0
      sigma_bearing: 0.02
      rate: 10.0
      seed: 2
